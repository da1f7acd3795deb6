"""Size sweep: the whole ``lineart render`` process against its floor, per stage per face.

    python bench/bench_scaling.py [--sizes 100k,300k,1m,5m] [--with-20m] [--repeat 3] [--json OUT]

For every bumpy sphere of the sweep (81,920 / 327,680 / 1,310,720 / 5,242,880 faces, and
20,971,520 once with ``--with-20m``), in ``--repeat`` rounds over all the sizes (smallest to
largest, then again), so that a drift of the host's speed over minutes hits every size alike
rather than biasing the per-face spread, and within a round floor and lineart alternate, so that
it hits both alike:

* the **floor**: a Python process that imports trimesh and embreex, loads the file with
  ``trimesh.load(path)``, builds one Embree scene and traces one ray (``bench_cli.py``'s
  baseline worker);
* **lineart**: ``lineart render MESH -o OUT.svg -q --stats`` (iso, 1024x1024), whose stage
  seconds come from its ``--stats`` JSON.

``--sizes 100k-stl,300k-stl,1m-stl,5m-stl`` runs the same spheres written as binary STL, which
stores every triangle with its own three corners: a soup, whose every vertex lineart welds back
(``clean``) and trimesh's default load merges (the floor).

Reported per size: the median of the per-repeat ratios lineart / floor (the pairs are measured
side by side, so the ratio is steadier than either time), the median times, CPU seconds (user +
sys from ``wait4``), the median seconds per million faces of each stage, and for the stages that
scale with the outline rather than the faces (:data:`PER_COUNT`) milliseconds per 1000 candidate
edges, bevel edges, pieces or pixels drawn, with those counts; the floor's own import time beside lineart's
``import`` of the mesh readers (trimesh, once per process; timed apart from ``load``), peak RSS
(the largest ``ru_maxrss`` of the lineart runs, also per million faces), the **spread** of each
per-face figure (its largest over its smallest value across the sizes of the run), and the
**re-render** time: a new camera on a kept ``Renderer`` (median over four views after a first
iso render, in a separate process per round, which then also times the Embree scene built alone,
with nothing beside it: Embree's own cost per face, the least of the rounds). Nothing here asserts
a time: it only measures.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
SIZES = {
    "100k": "bumpy_sphere_80k",
    "300k": "bumpy_sphere_330k",
    "1m": "bumpy_sphere_1m",
    "5m": "bumpy_sphere_5m",
    "20m": "bumpy_sphere_20m",
    # the same spheres as binary STL soups (every corner its own vertex: all of them weld)
    "100k-stl": "bumpy_sphere_80k.stl",
    "300k-stl": "bumpy_sphere_330k.stl",
    "1m-stl": "bumpy_sphere_1m.stl",
    "5m-stl": "bumpy_sphere_5m.stl",
}
#: Stages shown per million faces, in pipeline order (``lineart render --stats`` names).
#: ``embree_overlap``: the seconds the Embree build ran beside the classification, counted in both.
STAGES = (
    "load",
    "clean",
    "embree_scene",
    "intersections",
    "classify",
    "bevels",
    "embree_overlap",
    "visibility",
    "perceptual",
    "chain",
    "outer",
)
#: Output-sensitive stages: seconds per 1000 of what they are linear in (``--stats`` counts):
#: the bevel test works on the edges turning by 2 degrees to the crease angle (``bevel_edges``:
#: how finely the surface's curvature is cut, not how many faces it has); visibility splits and
#: tests the candidate edges; the per-pixel test casts a ray per pixel centre along the visible
#: lines (``pen_down_px``: the drawn length, pixels); the chaining and the outer-width pass work
#: on the pieces.
PER_COUNT = (
    ("bevels", "bevel_edges"),
    ("visibility", "candidate_edges"),
    ("perceptual", "pieces"),
    ("perceptual", "pen_down_px"),
    ("chain", "pieces"),
    ("outer", "pieces"),
)
REVIEWS = ("front", "right", "top", "left")


def run(cmd: list[str]) -> dict[str, Any]:
    """Run ``cmd``: wall seconds, CPU seconds, peak RSS (KiB), exit status, stdout."""
    with tempfile.TemporaryFile("w+") as fo, tempfile.TemporaryFile("w+") as fe:
        t = time.perf_counter()
        proc = subprocess.Popen(cmd, stdout=fo, stderr=fe, text=True)
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - t
        proc.returncode = os.waitstatus_to_exitcode(status)
        fo.seek(0)
        fe.seek(0)
        out, err = fo.read(), fe.read()
    return {
        "wall": wall,
        "cpu": usage.ru_utime + usage.ru_stime,
        "maxrss_kb": int(usage.ru_maxrss),
        "returncode": proc.returncode,
        "stdout": out,
        "stderr": err[-2000:],
    }


def _json_tail(text: str) -> dict[str, Any]:
    i = text.find("{")
    try:
        return json.loads(text[i:]) if i >= 0 else {}
    except json.JSONDecodeError:
        return {}


def rerender_worker(path: str, threads: int | None) -> None:
    """In this process: a Renderer, one iso render, then one render per :data:`REVIEWS` view;
    prints their seconds (whole ``render()`` call and its stages) as JSON."""
    import numpy as np

    np._core.multiarray._set_madvise_hugepage(False)  # as the CLI process does
    from lineart.recipe import Renderer

    r = Renderer(path) if threads is None else Renderer(path, threads=threads)  # (older code: no threads)
    r.render(view="iso")
    views = []
    for view in REVIEWS:
        t = time.perf_counter()
        d = r.render(view=view)
        wall = time.perf_counter() - t
        stages = {k: v for k, v in d.stats["seconds"].items() if k not in r.timings}
        views.append({"view": view, "wall": wall, "stages": stages})
    from lineart.lines.visibility import Occluder

    builds = []  # the Embree scene alone (no overlap, warm process): Embree's own cost per face
    for _ in range(3):
        t = time.perf_counter()
        Occluder(r.mesh)
        builds.append(time.perf_counter() - t)
    print(json.dumps({"views": views, "embree_alone": min(builds)}))


def _lineart_cmd() -> list[str]:
    exe = Path(sys.executable).with_name("lineart")
    return [str(exe)] if os.access(exe, os.X_OK) else [sys.executable, "-m", "lineart.cli"]


def sweep(names: list[str], repeat: int, threads: int | None, probes: list[float]) -> list[dict[str, Any]]:
    """The rows of the table; ``probes`` gets :func:`benchutil.host_probe` before every round
    and after the last (seconds)."""
    import make_meshes
    from benchutil import host_probe

    specs = [make_meshes.spec(n) for n in names]
    make_meshes.ensure_in_subprocess(specs)
    rows = []
    Runs = dict[str, list[dict[str, Any]]]
    runs: dict[str, Runs] = {s.name: {"floor": [], "lineart": [], "rerender": []} for s in specs}
    with tempfile.TemporaryDirectory() as tmp:

        def one_round(spec: Any, i: int, n: int) -> None:
            path = str(spec.path)
            floor_cmd = [sys.executable, str(HERE / "bench_cli.py"), "--baseline-worker", path]
            la_cmd = _lineart_cmd() + ["render", path, "-o", str(Path(tmp) / "x.svg"), "-q", "--stats"]
            rr_cmd = [sys.executable, str(HERE / "bench_scaling.py"), "--rerender-worker", path]
            if threads:
                la_cmd += ["--threads", str(threads)]
                rr_cmd += ["--threads", str(threads)]
            print(f"[{spec.name}] round {i + 1}/{n}: floor, lineart, re-render", file=sys.stderr, flush=True)
            got = runs[spec.name]
            for what, cmd in (("floor", floor_cmd), ("lineart", la_cmd), ("rerender", rr_cmd)):
                got[what].append(run(cmd))
                if got[what][-1]["returncode"] != 0:
                    print(f"[{spec.name}] {what} FAILED:\n{got[what][-1]['stderr']}", file=sys.stderr)

        # rounds over all sizes (0.08M, 0.33M, ... then again), so that a drift of the host's
        # speed over minutes hits every size alike instead of biasing the per-face spread
        swept = [s for s in specs if s.size != "20m"]
        for i in range(repeat):
            probes.append(host_probe())
            for spec in swept:
                one_round(spec, i, repeat)
        probes.append(host_probe())
        for spec in specs:
            if spec.size == "20m":
                one_round(spec, 0, 1)
        for spec in specs:
            got = runs[spec.name]
            pairs = zip(got["floor"], got["lineart"])
            ok = [(f, la) for f, la in pairs if f["returncode"] == 0 and la["returncode"] == 0]
            if not ok:
                rows.append({"mesh": spec.name, "ok": False})
                continue
            reports = [_json_tail(la["stdout"]) for _, la in ok]
            faces = int(reports[0].get("faces", 0))
            floor_steps = [_json_tail(f["stdout"]) for f, _ in ok]
            rerenders = [_json_tail(r["stdout"]) for r in got["rerender"] if r["returncode"] == 0]
            views = [v for rr in rerenders for v in rr.get("views", [])]
            alone = [rr["embree_alone"] for rr in rerenders if rr.get("embree_alone") is not None]
            stages = {s: statistics.median(rep["seconds"].get(s, 0.0) for rep in reports) for s in ("import", *STAGES)}
            rows.append(
                {
                    "mesh": spec.name,
                    "ok": True,
                    "faces": faces,
                    "runs": len(ok),
                    "floor_wall": statistics.median(f["wall"] for f, _ in ok),
                    "lineart_wall": statistics.median(la["wall"] for _, la in ok),
                    "ratio": statistics.median(la["wall"] / f["wall"] for f, la in ok),
                    "ratios": [la["wall"] / f["wall"] for f, la in ok],
                    "lineart_cpu": statistics.median(la["cpu"] for _, la in ok),
                    "floor_cpu": statistics.median(f["cpu"] for f, _ in ok),
                    "peak_rss_kb": max(la["maxrss_kb"] for _, la in ok),
                    "floor_rss_kb": max(f["maxrss_kb"] for f, _ in ok),
                    "stages": stages,
                    "counts": {
                        "candidate_edges": int(reports[0].get("candidate_edges", 0)),
                        "bevel_edges": int(reports[0].get("bevel_edges", 0)),
                        "pieces": int(reports[0].get("pieces", 0)),
                        "pen_down_px": float(reports[0].get("travel", {}).get("total", {}).get("pen_down_px", 0.0)),
                    },
                    "floor_steps": {
                        k: statistics.median(float(r.get(k, 0.0)) for r in floor_steps)
                        for k in ("import", "load", "embree_scene")
                    },
                    "rerender": statistics.median(v["wall"] for v in views) if views else None,
                    "embree_alone": min(alone) if alone else None,
                    "rerender_classify": statistics.median(v["stages"].get("classify", 0.0) for v in views)
                    if views
                    else None,
                    "rerender_views": views,
                    "rerender_rounds": [
                        statistics.median(v["wall"] for v in rr["views"]) for rr in rerenders if rr.get("views")
                    ],
                }
            )
    return rows


def table(rows: list[dict[str, Any]]) -> str:
    ok = [r for r in rows if r.get("ok")]
    head = ["", *[f"{r['faces'] / 1e6:.2f}M" for r in ok], "max/min"]
    lines = [head]

    def add(label: str, fmt: Any, value: Any = None) -> None:
        """A row of ``fmt(r)`` per size; with ``value(r)`` (a per-face figure) also its spread."""
        values = [value(r) for r in ok] if value is not None else []
        spread = f"{max(values) / min(values):.2f}" if len(values) > 1 and min(values) > 0 else ""
        lines.append([label, *[fmt(r) for r in ok], spread])

    add("floor wall (s, median)", lambda r: f"{r['floor_wall']:.2f}")
    add("lineart wall (s, median)", lambda r: f"{r['lineart_wall']:.2f}")
    add("ratio lineart/floor (median of pairs)", lambda r: f"{r['ratio']:.2f}x")
    add("  the pairs", lambda r: " ".join(f"{x:.2f}" for x in r["ratios"]))
    add("lineart wall per M faces (s)", lambda r: f"{r['lineart_wall'] / (r['faces'] / 1e6):.2f}")
    add("lineart CPU (s)", lambda r: f"{r['lineart_cpu']:.2f}")
    add("  import of the mesh readers (s, once per process)", lambda r: f"{r['stages'].get('import', 0.0):.3f}")
    for s in STAGES:

        def per_m(r: dict[str, Any], s: str = s) -> float:
            return float(r["stages"][s] / (r["faces"] / 1e6))

        add(f"  {s} (s per M faces)", lambda r, f=per_m: f"{f(r):.3f}", per_m)
        if s == "embree_scene" and all(r.get("embree_alone") for r in ok):

            def alone(r: dict[str, Any]) -> float:
                return float(r["embree_alone"] / (r["faces"] / 1e6))

            add("    the same build alone, warm process", lambda r: f"{alone(r):.3f}", alone)
    add("floor's import of numpy, trimesh, embreex (s)", lambda r: f"{r['floor_steps']['import']:.3f}")
    add("candidate edges", lambda r: f"{r['counts']['candidate_edges']:,}")
    add("bevel edges (turning 2 deg to the crease angle)", lambda r: f"{r['counts'].get('bevel_edges', 0):,}")
    add("pieces", lambda r: f"{r['counts']['pieces']:,}")
    add("drawn length (px)", lambda r: f"{r['counts']['pen_down_px']:,.0f}")
    for s, count in PER_COUNT:
        name = "px drawn" if count == "pen_down_px" else count.replace("_", " ")

        def per_k(r: dict[str, Any], s: str = s, c: str = count) -> float:
            n = r["counts"].get(c, 0)
            return float(1e6 * r["stages"].get(s, 0.0) / n) if n else 0.0

        add(f"  {s} (ms per 1000 {name})", lambda r, f=per_k: f"{f(r):.2f}" if f(r) else "-", per_k)
    add("re-render, new view (s)", lambda r: "-" if r["rerender"] is None else f"{r['rerender']:.3f}")
    add("  the rounds (median of each)", lambda r: " ".join(f"{x:.3f}" for x in r.get("rerender_rounds", [])))
    add("  of it classify (s)", lambda r: "-" if r["rerender"] is None else f"{r['rerender_classify']:.3f}")
    add("peak RSS lineart (MiB)", lambda r: f"{r['peak_rss_kb'] / 1024:,.0f}")
    add("peak RSS per M faces (GiB)", lambda r: f"{r['peak_rss_kb'] / 1024**2 / (r['faces'] / 1e6):.2f}")
    add("peak RSS floor (MiB)", lambda r: f"{r['floor_rss_kb'] / 1024:,.0f}")
    widths = [max(len(row[i]) for row in lines) for i in range(len(head))]
    return "\n".join(
        "  ".join(c.ljust(widths[0]) if i == 0 else c.rjust(widths[i]) for i, c in enumerate(row)) for row in lines
    )


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument(
        "--sizes",
        default="100k,300k,1m,5m",
        help="size classes (100k 300k 1m 5m 20m; 100k-stl .. 5m-stl: the same as STL soups) or mesh names",
    )
    p.add_argument("--with-20m", action="store_true", help="add the 20M-face sphere (one run)")
    p.add_argument("--repeat", type=int, default=3, help="floor/lineart pairs per size (default 3; 20m: 1)")
    p.add_argument("--threads", type=int, help="pass --threads N to lineart")
    p.add_argument("--json", metavar="OUT", help="write all figures as JSON")
    p.add_argument("--rerender-worker", metavar="MESH", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.rerender_worker:
        rerender_worker(args.rerender_worker, args.threads)
        return 0
    sys.path.insert(0, str(HERE))
    from benchutil import allow_bytecode, lineart_version

    allow_bytecode()

    names = [SIZES.get(s.strip(), s.strip()) for s in args.sizes.split(",") if s.strip()]
    if args.with_20m and SIZES["20m"] not in names:
        names.append(SIZES["20m"])
    version = lineart_version()
    probes: list[float] = []
    rows = sweep(names, max(1, args.repeat), args.threads, probes)
    with open("/proc/loadavg") as fh:
        load = fh.read().split()[:3]
    print(f"{version}; {os.cpu_count()} CPUs; load average at the end {' '.join(load)}")
    print(table(rows))
    spread = max(probes) / min(probes) if probes else float("nan")
    print(
        "host probe, a fixed Python workload before each round and after the last (ms): "
        + " ".join(f"{x * 1e3:.1f}" for x in probes)
        + f"; max/min {spread:.2f} (over about 1.05, the host's speed moved during the sweep)"
    )
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(
            json.dumps(
                {
                    "lineart": version,
                    "date": time.strftime("%Y-%m-%d %H:%M"),
                    "cpus": os.cpu_count(),
                    "loadavg_end": load,
                    "host_probe_s": probes,
                    "rows": rows,
                },
                indent=2,
            )
        )
    return 0 if all(r.get("ok") for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
