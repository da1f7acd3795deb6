"""Smooth contours against mesh silhouettes over several cameras, measured with the per-pixel oracle.

    python bench/contour_sweep.py [MESH ...] [--size W H] [--tol PX] [--json OUT]

For each mesh (names under tests/data; default: the organic shared meshes) and each of seven
cameras (iso; front, top, left in perspective and orthographic) lineart draws the mesh-edge mode
and ``contours="smooth"``; the oracle of tests/oracle.py gives the reference lines. Printed per
view: recall and precision of both modes (tolerance ``--tol`` pixels), the path count of the
outline layer (``silhouette`` / ``contour``) per 1000 px of its length, and the total turning
of the outline paths per 1000 px (radians; jitter). Nothing is asserted.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT))

import oracle  # noqa: E402

import lineart  # noqa: E402
import lineart.core.pathops as pathops  # noqa: E402

MESHES = ["blobby-shuffled.off", "diplodocus.off", "triceratops.off", "three_peaks.off", "yxa.glb"]
VIEWS = [
    ("iso", False),
    ("front", False),
    ("top", False),
    ("left", False),
    ("front", True),
    ("top", True),
    ("left", True),
]
LAYERS = ("silhouette", "contour", "border", "crease", "material", "intersection")


def outline_figures(drawing: lineart.Drawing, layer: str) -> tuple[int, float, float]:
    paths = drawing.paths(layer)
    length = float(pathops.path_lengths(paths).sum()) if len(paths) else 0.0
    turning = pathops.total_turning(paths) if len(paths) else 0.0
    return len(paths), length, turning


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("meshes", nargs="*", default=MESHES)
    ap.add_argument("--size", nargs=2, type=int, default=(800, 600), metavar=("W", "H"))
    ap.add_argument("--tol", type=float, default=1.5)
    ap.add_argument("--json", help="write the rows to this file")
    args = ap.parse_args()
    w, h = args.size
    rows = []
    print(
        f"{'mesh':20s} {'view':12s} {'R mesh':>7s} {'R sm':>7s} {'P mesh':>7s} {'P sm':>7s} "
        f"{'n/kpx mesh':>10s} {'n/kpx sm':>9s} {'turn/kpx mesh':>13s} {'turn/kpx sm':>11s}"
    )
    for name in args.meshes:
        r = lineart.Renderer(ROOT / "tests" / "data" / name)
        om = oracle.load_mesh(ROOT / "tests" / "data" / name)
        for view, ortho in VIEWS:
            mesh_mode = r.render(view=view, ortho=ortho, size=(w, h))
            smooth = r.render(view=view, ortho=ortho, size=(w, h), contours="smooth")
            ref = oracle.reference_lines(om, mesh_mode.camera.to_dict(), crease_deg=60.0)
            row = {"mesh": name, "view": view + (" ortho" if ortho else "")}
            for mode, d, layer in (("mesh", mesh_mode, "silhouette"), ("smooth", smooth, "contour")):
                res = oracle.compare(oracle.rasterize_lines(d.svg_string(), w, h, layers=LAYERS), ref, tol=args.tol)
                n, length, turning = outline_figures(d, layer)
                row[mode] = {
                    "recall": res["recall"],
                    "precision": res["precision"],
                    "paths": n,
                    "length_px": length,
                    "paths_per_kpx": 1000 * n / max(length, 1e-9),
                    "turning_per_kpx": 1000 * turning / max(length, 1e-9),
                }
            rows.append(row)
            m, s = row["mesh"], row["smooth"]
            print(
                f"{name:20s} {row['view']:12s} {m['recall']:7.4f} {s['recall']:7.4f} {m['precision']:7.4f} "
                f"{s['precision']:7.4f} {m['paths_per_kpx']:10.1f} {s['paths_per_kpx']:9.1f} "
                f"{m['turning_per_kpx']:13.1f} {s['turning_per_kpx']:11.1f}",
                flush=True,
            )
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
