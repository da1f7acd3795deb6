"""Compare lineart's drawings of the shared meshes with the per-pixel oracle and report.

Usage (from the repository root or anywhere)::

    python tests/oracle_report.py [MESH ...] [--out DIR] [--size W H] [--crease DEG] [--tol PX]

MESH names are paths relative to tests/data (e.g. ``nut.ply``, ``regr01/regr01.obj``) or any
mesh path; without them every shared mesh is used. For each mesh lineart renders an auto-framed
iso view; the oracle builds the reference for the same camera. Prints a table of precision,
recall, F1, reference pixels, drawn pixels and seconds (lineart / oracle), and writes into DIR
(default: oracle_report/ in the system temp folder) ``<mesh>_overlay.png``: on white, reference-only pixels red,
drawn-only pixels blue, agreement black; plus ``<mesh>_reference.png``, ``<mesh>_drawn.png``
and the SVG.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from PIL import Image

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent))

import oracle  # noqa: E402
from common import shared_meshes  # noqa: E402

DATA = HERE / "data"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("meshes", nargs="*", help="mesh names under tests/data, or paths")
    parser.add_argument(
        "--out", default=str(Path(tempfile.gettempdir()) / "oracle_report"), help="directory for overlay PNGs"
    )
    parser.add_argument("--size", nargs=2, type=int, default=(1024, 1024), metavar=("W", "H"))
    parser.add_argument("--crease", type=float, default=60.0, help="crease angle, degrees")
    parser.add_argument("--tol", type=float, default=1.5, help="distance tolerance, pixels")
    args = parser.parse_args(argv)

    import lineart

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    names = args.meshes or shared_meshes()
    header = (
        f"{'mesh':28s} {'precision':>9s} {'recall':>7s} {'F1':>7s} {'ref px':>7s} {'drawn px':>8s} "
        f"{'lineart s':>9s} {'oracle s':>8s}"
    )
    print(header)
    print("-" * len(header))
    worst = 1.0
    for name in names:
        path = Path(name) if Path(name).exists() and not (DATA / name).exists() else DATA / name
        stem = name.replace("/", "_").replace("\\", "_")
        try:
            t0 = time.perf_counter()
            drawing = lineart.render(path, view="iso", size=tuple(args.size))
            cam = drawing.camera.to_dict()
            svg = drawing.svg_string()
            t1 = time.perf_counter()
            reference = oracle.reference_lines(oracle.load_mesh(path), cam, crease_deg=args.crease)
            t2 = time.perf_counter()
        except Exception as exc:  # noqa: BLE001 - report and go on with the other meshes
            print(f"{name:28s} ERROR {type(exc).__name__}: {exc}")
            worst = 0.0
            continue
        drawn = oracle.rasterize_lines(svg, int(cam["width"]), int(cam["height"]))
        res = oracle.compare(drawn, reference, tol=args.tol)
        worst = min(worst, res["precision"], res["recall"])
        Image.fromarray(oracle.overlay(drawn, reference, tol=args.tol)).save(out / f"{stem}_overlay.png")
        Image.fromarray(np.where(reference, 0, 255).astype(np.uint8)).save(out / f"{stem}_reference.png")
        Image.fromarray(np.where(drawn, 0, 255).astype(np.uint8)).save(out / f"{stem}_drawn.png")
        (out / f"{stem}.svg").write_text(svg)
        print(
            f"{name:28s} {res['precision']:9.4f} {res['recall']:7.4f} {res['f1']:7.4f} "
            f"{int(reference.sum()):7d} {int(drawn.sum()):8d} {t1 - t0:9.2f} {t2 - t1:8.2f}"
        )
    print(f"overlays in {out} (red = reference only, blue = drawn only, black = agreement)")
    return 0 if worst >= 0.98 else 1


if __name__ == "__main__":
    sys.exit(main())
