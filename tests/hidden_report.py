"""Compare lineart's hidden layer of the shared meshes with the hidden-line reference.

Usage (from the repository root or anywhere)::

    python tests/hidden_report.py [MESH ...] [--cameras iso,front-ortho] [--size N] [--max-qi N]

For every mesh (default: all of tests/data) and camera (``iso``: the auto-framed perspective iso
view of tests/test_oracle_pipeline.py, 1024 px; ``front-ortho``: the orthographic front view,
512 px, as in tests/test_hidden.py; any other named view, with ``-ortho`` for orthographic, at
``--size``, default 1024) it prints:

* ``P`` / ``R``: hidden-layer precision and recall at 1.5 px against the reference hidden
  samples (tests/hidden_oracle.py), visible wins applied on both sides, neutral samples left out;
* ``P0`` / ``R0``: the same with ``hidden_under_visible=True`` against the reference without
  the visible-wins rule;
* ``QI``: share of reference samples (away from split points, not ambiguous) whose count (either
  of its two counts), capped at ``max_qi + 1``, equals the QI of the lineart piece holding them
  (``--max-qi``, default 3);
  ``amb``: share of the matched samples left out as ambiguous; ``two``: share of the compared
  samples with two right counts (with and without grazing hits); ``QIlim``: the same agreement
  with the ambiguous samples compared too, by their own count or a limit (the counts of the rays
  0.01 px beside them); ``neut``: share of the hidden
  samples (QI >= 1, less visible wins) left out of P/R as neutral;
  ``matched``: share of mesh-edge samples lying on some lineart piece;
* ``over0 -> over``: share of hidden ink within 1.5 px of visible ink, without and with the
  visible-wins rule;
* seconds for lineart and for the reference.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent))

import hidden_oracle as ho  # noqa: E402
import oracle  # noqa: E402
from common import shared_meshes  # noqa: E402

DATA = HERE / "data"
TOL = 1.5
CAMERAS = ("iso", "front-ortho")
#: Image sizes of the cameras of tests/test_hidden.py (others: ``--size``).
SIZES = {"iso": 1024, "front-ortho": 512}


def _ink(drawing: Any) -> tuple[np.ndarray, np.ndarray]:
    """(hidden ink points, visible ink points) of a drawing, every 0.25 px."""
    hid = ho.paths_ink(drawing.paths("hidden"))
    parts = [ho.paths_ink(layer.paths) for layer in drawing.layers if layer.kind == "lines" and layer.name != "hidden"]
    vis = np.concatenate(parts) if parts else np.zeros((0, 2))
    return hid, vis


def evaluate(name: str, camera: str = "iso", size: int | None = None, max_qi: int = 3) -> dict[str, float]:
    """All the figures of the module docstring for one mesh (a tests/data name or a path) and
    camera (a view name, ``-ortho`` suffix for orthographic; ``size`` None: :data:`SIZES` or 1024)."""
    import lineart

    size = size or SIZES.get(camera, 1024)
    path = DATA / name if (DATA / name).exists() else Path(name)
    view, _, ortho = camera.partition("-")
    t0 = time.perf_counter()
    renderer = lineart.Renderer(path)
    kw = dict(view=view, ortho=ortho == "ortho", size=(size, size), hidden=True)
    drawing = renderer.render(**kw)
    kept = renderer.render(**kw, hidden_under_visible=True)
    levels = renderer.render(**kw, max_qi=max_qi)
    t1 = time.perf_counter()
    mesh = renderer.mesh
    cam = drawing.camera.to_dict()
    ref = ho.reference(mesh.vertices, mesh.faces, mesh.face_material, cam)
    shown = oracle.reference_lines(oracle.load_mesh(path), cam)
    t2 = time.perf_counter()
    hid, vis = _ink(drawing)
    hid0, vis0 = _ink(kept)
    px = ref.samples.px
    neutral = ref.neutral(shown=shown)
    pr = ho.precision_recall(hid, px[ref.hidden(shown=shown)], TOL, neutral_px=px[neutral])
    pr0 = ho.precision_recall(
        hid0, px[ref.hidden(visible_wins=False)], TOL, neutral_px=px[ref.neutral(visible_wins=False)]
    )
    # hidden samples that the layer would draw (QI >= 1, less visible wins) left out as neutral
    base = ref.hidden(shown=shown, ambiguous=True)
    qa = ho.qi_agreement(ref, levels.pieces, mesh.edges, cap=max_qi + 1)
    ql = ho.qi_agreement(ref, levels.pieces, mesh.edges, cap=max_qi + 1, limits=True)
    return {
        "precision": pr["precision"],
        "recall": pr["recall"],
        "precision_keep": pr0["precision"],
        "recall_keep": pr0["recall"],
        "qi_agreement": qa["agreement"],
        "qi_matched": qa["matched"],
        "qi_ambiguous": qa["ambiguous"],
        "qi_two_counts": qa["two_counts"],
        "qi_limits": ql["agreement"],
        "neutral": float((base & neutral).sum() / max(base.sum(), 1)),
        "qi_compared": qa["compared"],
        "over_keep": ho.near_fraction(hid0, vis0, TOL) if len(hid0) else 0.0,
        "over": ho.near_fraction(hid, vis, TOL) if len(hid) else 0.0,
        "hidden_ink_px": 0.25 * len(hid),
        "hidden_ink_keep_px": 0.25 * len(hid0),
        "samples": float(len(px)),
        "intersections": float(ref.n_intersections),
        "lineart_s": t1 - t0,
        "reference_s": t2 - t1,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("meshes", nargs="*", help="mesh names under tests/data, or paths")
    parser.add_argument("--cameras", default=",".join(CAMERAS), help="comma-separated: iso, front-ortho, top, ...")
    parser.add_argument("--size", type=int, default=None, help="image size, pixels (square; default per camera)")
    parser.add_argument("--max-qi", type=int, default=3, help="QI levels compared (default 3)")
    args = parser.parse_args(argv)
    names = args.meshes or shared_meshes()
    head = (
        f"{'mesh':24s} {'camera':11s} {'P':>6s} {'R':>6s} {'P0':>6s} {'R0':>6s} {'QI':>6s} {'amb':>5s} {'two':>5s} "
        f"{'QIlim':>6s} {'neut':>5s} {'matched':>7s} "
        f"{'over0':>6s} {'over':>6s} {'ink px':>7s} {'lineart s':>9s} {'ref s':>6s}"
    )
    print(head)
    print("-" * len(head))
    worst = 1.0
    for name in names:
        for camera in args.cameras.split(","):
            try:
                r = evaluate(name, camera, args.size, args.max_qi)
            except Exception as exc:  # noqa: BLE001 - report and go on with the others
                print(f"{name:24s} {camera:11s} ERROR {type(exc).__name__}: {exc}")
                worst = 0.0
                continue
            worst = min(worst, r["precision"], r["recall"])
            print(
                f"{name:24s} {camera:11s} {r['precision']:6.4f} {r['recall']:6.4f} {r['precision_keep']:6.4f} "
                f"{r['recall_keep']:6.4f} {r['qi_agreement']:6.4f} {r['qi_ambiguous']:5.3f} {r['qi_two_counts']:5.3f} "
                f"{r['qi_limits']:6.4f} "
                f"{r['neutral']:5.3f} "
                f"{r['qi_matched']:7.3f} {r['over_keep']:6.3f} "
                f"{r['over']:6.3f} {r['hidden_ink_px']:7.0f} {r['lineart_s']:9.2f} {r['reference_s']:6.2f}"
            )
    return 0 if worst >= 0.98 else 1


if __name__ == "__main__":
    sys.exit(main())
