"""Smooth-surface curves (lineart.curves.contours) next to the mesh-edge line step.

    python bench/bench_contours.py [--levels 5,6,7,8]

For a bumpy icosphere of each subdivision level (level 8: 1.3M faces) one Renderer draws the
iso view four times: mesh mode, ``contours="smooth"`` (cold: builds the smooth vertices),
the same again (warm), and smooth contours with suggestive contours and the terminator (cold
curvature tensors). Printed per run: the line step (classify + visibility + perceptual) and
the curve step (``stats['seconds']['curves']``), seconds. Nothing is asserted.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import trimesh

import lineart


def bumpy_sphere(level: int) -> trimesh.Trimesh:
    m = trimesh.creation.icosphere(level)
    v = m.vertices
    m.vertices = v * (1 + 0.01 * np.sin(7 * v[:, 0:1]) * np.cos(5 * v[:, 1:2]))
    return m


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--levels", default="5,6,7,8", help="icosphere subdivision levels")
    args = ap.parse_args()
    runs = (
        ("mesh", {}),
        ("smooth cold", {"contours": "smooth"}),
        ("smooth warm", {"contours": "smooth"}),
        ("all curves", {"contours": "smooth", "suggestive": True, "terminator": True}),
    )
    for level in (int(x) for x in args.levels.split(",")):
        r = lineart.Renderer(bumpy_sphere(level))
        r.occluder  # the scene is shared and not counted
        for name, kw in runs:
            t = time.perf_counter()
            d = r.render(view="iso", **kw)
            total = time.perf_counter() - t
            sec = d.stats["seconds"]
            lines = sum(sec.get(k, 0.0) for k in ("classify", "bevels", "visibility", "perceptual"))
            print(
                f"{r.mesh.n_faces:>9,d} faces  {name:12s} lines {lines:6.2f}s  curves "
                f"{sec.get('curves', 0.0):6.2f}s  render {total:6.2f}s",
                flush=True,
            )


if __name__ == "__main__":
    main()
