"""Pen-up travel of plot-ready output (lineart.plot.prepare) against the unoptimized order and vpype.

    python bench/bench_plot.py [--meshes nut.ply,...] [--json OUT] [--no-vpype] [--two-opt-max N]

For every shared mesh (``tests/data``) drawn as a plotter user would (iso view, crease 30,
hidden lines, hatched tones, A4), per layer and in total (mm):

* ``input``: pen-up travel of the paths in the order the pipeline emits them;
* ``unordered``: the same after de-duplication, simplification and dashes, before ordering
  (the paths every other column orders);
* ``greedy``: lineart's nearest-neighbour pass alone; ``lineart``: what ``prepare`` emits
  (greedy + 2-opt / or-opt + loop rotation + merging of touching paths);
* ``vpype_linesort``: ``vpype linesort`` on the ``unordered`` paths, and
  ``vpype_linesort_2opt``: ``linesort --two-opt`` (only on layers of at most ``--two-opt-max``
  paths: its passes are quadratic);
* the seconds each took.

Pen-up is the travel between consecutive paths of a layer (vpype's ``pen_up_length``).
Nothing is asserted: this only measures.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from benchutil import ROOT, lineart_version

MESHES = [
    "nut.ply",
    "airplane.ply",
    "blobby-shuffled.off",
    "diplodocus.off",
    "openscad_example001.stl",
    "pinion.off",
    "regr01/regr01.obj",
    "three_peaks.off",
    "triceratops.off",
    "yxa.glb",
]


def measure(mesh: str, use_vpype: bool, two_opt_max: int) -> dict:
    import lineart
    import lineart.core.pathops as pathops
    import lineart.plot.order as order
    import lineart.plot.prepare as plot

    t = time.perf_counter()
    d = lineart.render(ROOT / "tests" / "data" / mesh, crease_deg=30, hidden=True, hatch=True, fill_tones=False)
    render_s = time.perf_counter() - t
    t = time.perf_counter()
    raw = plot.prepare(d, "A4", optimize=False, merge=False)
    prep_s = time.perf_counter() - t
    t = time.perf_counter()
    ours = plot.prepare(d, "A4")
    ours_s = time.perf_counter() - t - prep_s  # what ordering and merging add
    layers = {}
    for layer in raw.layers:
        st = ours.stats["plot"]["layers"][layer.name]
        t = time.perf_counter()
        greedy = order.order_paths(layer.paths, improve=False)
        greedy_s = time.perf_counter() - t
        layers[layer.name] = {
            "paths": len(layer.paths),
            "input": st["pen_up_input_mm"],
            "unordered": pathops.pen_up_length(layer.paths),
            "greedy": pathops.pen_up_length(greedy),
            "greedy_s": greedy_s,
            "lineart": st["pen_up_mm"],
            "lineart_paths": st["paths"],
        }
    if use_vpype:
        import vpype as vp
        import vpype_cli

        from lineart.vpype_plugin import PX_PER_MM, to_document

        doc = to_document(raw)
        for lid, layer in zip(sorted(doc.layers), raw.layers):
            single = vp.Document(page_size=doc.page_size)
            single.add(doc.layers[lid], 1)
            t = time.perf_counter()
            out = vpype_cli.execute("linesort", document=single)
            layers[layer.name]["vpype_linesort"] = out.layers[1].pen_up_length()[0] / PX_PER_MM
            layers[layer.name]["vpype_linesort_s"] = time.perf_counter() - t
            if len(layer.paths) <= two_opt_max:
                t = time.perf_counter()
                out = vpype_cli.execute("linesort --two-opt", document=single)
                layers[layer.name]["vpype_linesort_2opt"] = out.layers[1].pen_up_length()[0] / PX_PER_MM
                layers[layer.name]["vpype_linesort_2opt_s"] = time.perf_counter() - t
    total = {}
    for key in ("paths", "input", "unordered", "greedy", "lineart", "vpype_linesort", "vpype_linesort_2opt"):
        vals = [v[key] for v in layers.values() if key in v]
        if len(vals) == len(layers):
            total[key] = sum(vals)
    return {
        "mesh": mesh,
        "render_s": render_s,
        "prepare_s": prep_s,
        "order_s": ours_s,
        "layers": layers,
        "total": total,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--meshes", default=",".join(MESHES))
    ap.add_argument("--json", help="write the results here")
    ap.add_argument("--no-vpype", action="store_true")
    ap.add_argument("--two-opt-max", type=int, default=1500)
    args = ap.parse_args()
    results = [measure(m, not args.no_vpype, args.two_opt_max) for m in args.meshes.split(",") if m]
    print(lineart_version())
    head = (
        f"{'mesh':24s} {'paths':>6s} {'input':>9s} {'unorder':>9s} {'greedy':>9s} {'lineart':>9s} "
        f"{'linesort':>9s} {'ls 2opt':>9s}  ratio  vs ls  order_s"
    )
    print(head)
    for r in results:
        t = r["total"]
        ratio = t["lineart"] / t["unordered"] if t.get("unordered") else float("nan")
        vs = t["lineart"] / t["vpype_linesort"] if t.get("vpype_linesort") else float("nan")
        print(
            f"{r['mesh']:24s} {t['paths']:6d} {t['input']:9.0f} {t['unordered']:9.0f} {t['greedy']:9.0f} "
            f"{t['lineart']:9.0f} {t.get('vpype_linesort', float('nan')):9.0f} "
            f"{t.get('vpype_linesort_2opt', float('nan')):9.0f}  {ratio:5.3f}  {vs:5.3f}  {r['order_s']:6.2f}"
        )
    if args.json:
        Path(args.json).write_text(json.dumps({"version": lineart_version(), "results": results}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
