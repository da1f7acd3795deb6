"""Peak memory on big inputs (issue 6): a 5M-face mesh, and a ~100 MB ASCII STL.

    python bench/bench_memory.py [--subdivisions 9] [--ascii-subdivisions 7] [--json OUT]

The bar: peak resident memory under about 2 GB per million faces, on a 5M-face input, never
decimating. Measured here, never in the test suite.

* **5M faces**: a bumpy icosphere of subdivision 9 (``20 * 4**9 = 5,242,880`` faces, the
  ``make_meshes.bumpy_sphere`` surface: its silhouette folds into many loops from any view),
  generated on the fly in a child process into ``bench/data/bumpy_sphere_s9.ply`` (gitignored;
  kept for the next run). Measured twice, each in a fresh process:

  - ``lineart render MESH -o OUT.svg -q`` as a user runs it (default iso view, 1024x1024);
  - the same pipeline through the API, stage by stage, printing the process's peak RSS after
    each stage (load, clean, Embree scene, intersections, render, SVG), to show where the
    memory goes.

* **huge ASCII STL**: a bumpy icosphere of subdivision 7 (327,680 facets, ~100 MB of text)
  read by ``lineart info`` (load, clean, topology, edge classification): wall time and peak RSS.

Peak RSS is the child's own ``ru_maxrss`` from ``os.wait4`` (this parent imports neither numpy
nor trimesh, so nothing of it leaks into the figure).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
from benchutil import lineart_version

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "bench" / "data"
#: The bar of issue 6, bytes of peak RSS per million faces.
BAR_BYTES_PER_MFACE = 2 * 1000**3

_MAKE = """
import sys, time
sys.path.insert(0, {bench!r})
from make_meshes import bumpy_sphere
t = time.perf_counter()
m = bumpy_sphere({sub})
if {ascii}:
    import trimesh
    open({path!r}, "w").write(trimesh.exchange.stl.export_stl_ascii(m))
else:
    m.export({path!r})
print(len(m.faces), time.perf_counter() - t)
"""

_STAGES = """
import json, resource, sys, time
t0 = time.perf_counter()
def peak():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
rows = []
def mark(stage, t):
    rows.append({{"stage": stage, "seconds": round(time.perf_counter() - t, 3), "peak_rss_bytes": peak()}})
    print(json.dumps(rows[-1]), file=sys.stderr, flush=True)
    return time.perf_counter()
t = time.perf_counter()
import lineart
from lineart.mesh.clean import clean_mesh
from lineart.mesh.io import read
t = mark("import", t)
raw = read({path!r})
t = mark("load", t)
mesh = clean_mesh(raw)
del raw
t = mark("clean", t)
r = lineart.Renderer(mesh)
import numpy as np
r.occluder.intersect(np.zeros((1, 3)), np.array([[0.0, 0.0, 1.0]]), np.array([1.0]))
t = mark("embree scene", t)
r.intersections
t = mark("intersections", t)
d = r.render()
t = mark("render (classify, visibility, chaining)", t)
svg = d.svg_string()
t = mark("svg", t)
print(json.dumps({{"faces": mesh.n_faces, "stages": rows, "paths": sum(len(l.paths) for l in d.layers),
                  "svg_bytes": len(svg), "total_seconds": time.perf_counter() - t0}}))
"""


def run(cmd: list[str]) -> dict[str, Any]:
    """Run ``cmd``; its wall seconds, peak RSS (bytes, the child's own ``ru_maxrss``), output."""
    t = time.perf_counter()
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        p = subprocess.Popen(cmd, stdout=out, stderr=err, cwd=ROOT)
        _, status, usage = os.wait4(p.pid, 0)
        wall = time.perf_counter() - t
        out.seek(0)
        err.seek(0)
        stdout, stderr = out.read().decode(), err.read().decode()
    code = os.waitstatus_to_exitcode(status)
    if code != 0:
        raise SystemExit(f"{' '.join(cmd[:3])} ... failed with status {code}:\n{stderr[-2000:]}")
    return {
        "wall_seconds": round(wall, 2),
        "peak_rss_bytes": usage.ru_maxrss * 1024,
        "stdout": stdout,
        "stderr": stderr,
    }


def ensure_mesh(path: Path, subdivisions: int, ascii_stl: bool = False) -> int:
    """Build the bumpy sphere into ``path`` (in a child process) if it is missing; its faces."""
    if not path.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".part" + path.suffix)
        code = _MAKE.format(bench=str(ROOT / "bench"), sub=subdivisions, ascii=ascii_stl, path=str(tmp))
        r = run([sys.executable, "-c", code])
        tmp.replace(path)
        print(
            f"  built {path.name}: {int(r['stdout'].split()[0]):,} faces in {r['wall_seconds']} s "
            f"({path.stat().st_size / 1e6:.0f} MB)",
            file=sys.stderr,
        )
    return 20 * 4**subdivisions


def gib(n: float) -> str:
    return f"{n / 1024**3:.2f} GiB"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--subdivisions", type=int, default=9, help="icosphere subdivision of the big mesh (9: 5.24M faces)")
    p.add_argument("--ascii-subdivisions", type=int, default=7, help="of the ASCII STL (7: 327,680 facets, ~100 MB)")
    p.add_argument("--skip-stages", action="store_true", help="only the CLI run of the big mesh")
    p.add_argument("--json", metavar="OUT", help="write the results as JSON")
    args = p.parse_args(argv)

    results: dict[str, Any] = {"lineart": lineart_version(), "cpus": os.cpu_count()}
    print(results["lineart"])
    big = DATA / f"bumpy_sphere_s{args.subdivisions}.ply"
    faces = ensure_mesh(big, args.subdivisions)
    mfaces = faces / 1e6
    with tempfile.TemporaryDirectory() as tmp:
        cli = run([sys.executable, "-m", "lineart.cli", "render", str(big), "-o", str(Path(tmp) / "out.svg"), "-q"])
    per = cli["peak_rss_bytes"] / mfaces
    results["big_mesh"] = {
        "file": big.name,
        "faces": faces,
        "file_bytes": big.stat().st_size,
        "cli_wall_seconds": cli["wall_seconds"],
        "cli_peak_rss_bytes": cli["peak_rss_bytes"],
        "peak_rss_bytes_per_million_faces": round(per),
    }
    print(f"{big.name}: {faces:,} faces ({big.stat().st_size / 1e6:.0f} MB binary PLY)")
    print(
        f"  lineart render (whole process): {cli['wall_seconds']:.1f} s, peak RSS {gib(cli['peak_rss_bytes'])}"
        f" = {per / 1e9:.2f} GB per million faces (bar: {BAR_BYTES_PER_MFACE / 1e9:.0f} GB: "
        f"{'met' if per <= BAR_BYTES_PER_MFACE else 'OVER'})"
    )
    if not args.skip_stages:
        st = run([sys.executable, "-c", _STAGES.format(path=str(big))])
        report = json.loads(st["stdout"].strip().splitlines()[-1])
        results["big_mesh"]["stages"] = report["stages"]
        results["big_mesh"]["api_wall_seconds"] = st["wall_seconds"]
        print(
            f"  API, stage by stage (fresh process, {st['wall_seconds']:.1f} s, {report['paths']:,} paths, "
            f"SVG {report['svg_bytes'] / 1e6:.1f} MB):"
        )
        print(f"    {'stage':42s} {'seconds':>8s} {'peak RSS so far':>16s}")
        for row in report["stages"]:
            print(f"    {row['stage']:42s} {row['seconds']:8.2f} {gib(row['peak_rss_bytes']):>16s}")

    stl = DATA / f"bumpy_sphere_s{args.ascii_subdivisions}_ascii.stl"
    facets = ensure_mesh(stl, args.ascii_subdivisions, ascii_stl=True)
    info = run([sys.executable, "-m", "lineart.cli", "info", str(stl), "--json"])
    loaded = json.loads(info["stdout"])
    results["ascii_stl"] = {
        "file": stl.name,
        "facets": facets,
        "file_bytes": stl.stat().st_size,
        "info_wall_seconds": info["wall_seconds"],
        "info_peak_rss_bytes": info["peak_rss_bytes"],
        "faces_after_cleaning": loaded["faces"],
        "watertight": loaded["watertight"],
    }
    print(f"{stl.name}: {facets:,} facets, {stl.stat().st_size / 1e6:.0f} MB of ASCII")
    print(
        f"  lineart info (read, weld, clean, classify): {info['wall_seconds']:.1f} s, peak RSS "
        f"{gib(info['peak_rss_bytes'])}; {loaded['faces']:,} faces, watertight {loaded['watertight']}"
    )
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
