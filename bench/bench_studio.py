"""lineart studio: re-render latency through the HTTP API (request sent to SVG received).

    python bench/bench_studio.py [--meshes cad_100k,bumpy_sphere_1m] [--frames 6] [--size 1024x768] [--json OUT]

For each mesh a studio server runs in this process (one kept Renderer and Embree scene, as
`lineart studio` has); a real HTTP client asks for the iso view, then for ``--frames`` cameras
orbited 8 degrees apart, as the page does when the camera stops moving. Reported: mesh load and
scene build, the mesh download (bytes, seconds), the first drawing (which also finds the
self-intersections, once per mesh) and the re-render latency of the orbit frames (median,
min, max) with the server's own render seconds beside it.
"""

from __future__ import annotations

import argparse
import http.client
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import make_meshes
from benchutil import lineart_version


def _post(port: int, token: str, path: str, body: dict) -> tuple[int, dict, float]:
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=600)
    data = json.dumps(body).encode()
    t = time.perf_counter()
    conn.request(
        "POST",
        path,
        body=data,
        headers={"Host": f"127.0.0.1:{port}", "X-Lineart-Token": token, "Content-Type": "application/json"},
    )
    resp = conn.getresponse()
    raw = resp.read()
    dt = time.perf_counter() - t
    conn.close()
    return resp.status, json.loads(raw), dt


def _orbit(cam: dict, degrees: float) -> dict:
    eye, target = np.array(cam["eye"]), np.array(cam["target"])
    up = np.array(cam["up"], dtype=float)
    up /= np.linalg.norm(up)
    a = np.radians(degrees)
    v = eye - target
    v = v * np.cos(a) + np.cross(up, v) * np.sin(a) + up * np.dot(up, v) * (1 - np.cos(a))
    return dict(cam, eye=[float(x) for x in target + v])


def bench(path: Path, frames: int, size: tuple[int, int]) -> dict:
    from lineart.studio.server import make_server

    t = time.perf_counter()
    srv = make_server([str(path)])
    setup = time.perf_counter() - t
    srv.start_background()
    try:
        port, token = srv.port, srv.token
        conn = http.client.HTTPConnection("127.0.0.1", port, timeout=600)
        t = time.perf_counter()
        conn.request("GET", "/api/mesh/0", headers={"Host": f"127.0.0.1:{port}", "X-Lineart-Token": token})
        geometry = conn.getresponse().read()
        download = time.perf_counter() - t
        conn.close()
        status, view, _ = _post(
            port, token, "/api/view", {"mesh": 0, "view": "iso", "width": size[0], "height": size[1]}
        )
        cam = view["camera"]
        status, out, first = _post(port, token, "/api/render", {"mesh": 0, "camera": cam, "options": {}})
        assert status == 200, out
        latency, server = [], []
        for k in range(1, frames + 1):
            status, out, dt = _post(
                port, token, "/api/render", {"mesh": 0, "camera": _orbit(cam, 8.0 * k), "options": {}}
            )
            assert status == 200, out
            latency.append(dt)
            server.append(out["seconds"])
        faces = srv.session.slots[0].info()["faces"]
    finally:
        srv.stop()
    return {
        "mesh": path.name,
        "faces": faces,
        "size": f"{size[0]}x{size[1]}",
        "setup_s": setup,
        "mesh_bytes": len(geometry),
        "download_s": download,
        "first_s": first,
        "latency_median_s": statistics.median(latency),
        "latency_min_s": min(latency),
        "latency_max_s": max(latency),
        "server_median_s": statistics.median(server),
        "frames": frames,
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--meshes", default="cad_100k,bumpy_sphere_1m", help="benchmark mesh names (make_meshes.py)")
    p.add_argument("--frames", type=int, default=6, help="orbit frames per mesh (default 6)")
    p.add_argument("--size", default="1024x768", help="image size (default 1024x768)")
    p.add_argument("--json", help="write the results here")
    args = p.parse_args(argv)
    w, h = (int(v) for v in args.size.lower().split("x"))
    specs = [make_meshes.spec(n) for n in args.meshes.split(",") if n.strip()]
    paths = make_meshes.ensure_in_subprocess(specs)
    print(lineart_version())
    print(
        f"{'mesh':24} {'faces':>10} {'setup s':>8} {'mesh MB':>8} {'dl s':>6} {'first s':>8} "
        f"{'re-render median s':>19} {'min':>6} {'max':>6} {'server s':>9}"
    )
    rows = []
    for path in paths:
        r = bench(path, args.frames, (w, h))
        rows.append(r)
        print(
            f"{r['mesh']:24} {r['faces']:>10,} {r['setup_s']:>8.2f} {r['mesh_bytes'] / 1e6:>8.1f} "
            f"{r['download_s']:>6.2f} {r['first_s']:>8.2f} {r['latency_median_s']:>19.2f} "
            f"{r['latency_min_s']:>6.2f} {r['latency_max_s']:>6.2f} {r['server_median_s']:>9.2f}",
            flush=True,
        )
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps({"version": lineart_version(), "results": rows}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
