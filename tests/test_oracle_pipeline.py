"""Acceptance test: lineart's drawings of the shared meshes against the per-pixel oracle.

For every mesh in tests/data (see MANIFEST.md there): lineart renders an auto-framed iso view at
1024 x 1024; the oracle (tests/oracle.py, no lineart code) loads the same file itself and builds
the reference line image for the camera lineart used, with lineart's default crease angle of
60 degrees. The drawing's visible line layers, rasterized, must match the reference with
precision and recall of at least 0.98 within 1.5 px. On failure the overlay (reference-only
pixels red, drawn-only blue, agreement black) and both images are saved as PNGs in a temporary
directory that the assertion message names.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import lineart

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import oracle
from common import shared_meshes

DATA = Path(__file__).parent / "data"
SIZE = (1024, 1024)
CREASE_DEG = 60.0
TOL = 1.5
MIN_PRECISION = 0.98
MIN_RECALL = 0.98


def save_debug(out_dir: Path, stem: str, drawn: np.ndarray, reference: np.ndarray) -> list[Path]:
    """Write overlay, reference and drawn PNGs into out_dir; return their paths."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = [out_dir / f"{stem}_overlay.png", out_dir / f"{stem}_reference.png", out_dir / f"{stem}_drawn.png"]
    Image.fromarray(oracle.overlay(drawn, reference, tol=TOL)).save(paths[0])
    Image.fromarray(np.where(reference, 0, 255).astype(np.uint8)).save(paths[1])
    Image.fromarray(np.where(drawn, 0, 255).astype(np.uint8)).save(paths[2])
    return paths


@pytest.mark.parametrize("name", shared_meshes())
def test_pipeline_matches_oracle(name: str, tmp_path: Path) -> None:
    path = DATA / name
    drawing = lineart.render(path, view="iso", size=SIZE)
    cam = drawing.camera.to_dict()
    svg = drawing.svg_string()
    width, height = int(cam["width"]), int(cam["height"])
    assert (width, height) == SIZE

    reference = oracle.reference_lines(oracle.load_mesh(path), cam, crease_deg=CREASE_DEG)
    drawn = oracle.rasterize_lines(svg, width, height)
    res = oracle.compare(drawn, reference, tol=TOL)

    if res["precision"] < MIN_PRECISION or res["recall"] < MIN_RECALL:
        stem = name.replace("/", "_")
        paths = save_debug(tmp_path, stem, drawn, reference)
        (tmp_path / f"{stem}.svg").write_text(svg)
        msg = (
            f"{name}: precision {res['precision']:.4f} (>= {MIN_PRECISION}), "
            f"recall {res['recall']:.4f} (>= {MIN_RECALL}), f1 {res['f1']:.4f} at tol {TOL} px; "
            f"reference {int(reference.sum())} px, drawn {int(drawn.sum())} px; "
            f"debug images (red = reference only, blue = drawn only) in {tmp_path}: " + ", ".join(p.name for p in paths)
        )
        print(msg)
        pytest.fail(msg)
