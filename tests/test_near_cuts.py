"""Near-plane cuts: a camera whose near plane passes through the mesh draws the cut's outline.

An orthographic camera's near plane spans the whole image, so an eye inside the model (a plan
section of a building, a camera inside a part) cuts every face it passes through; the clipped
faces end along the cut, an occluding boundary the per-pixel reference (tests/oracle.py) sees
as a line. Before lineart drew these cuts, the nut's outline below an orthographic eye at its
centre was missing: recall 0.49 against the reference.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

import lineart
from lineart.lines.cuts import near_cuts

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import oracle

DATA = Path(__file__).parent / "data"
NUT_CENTRE = [81.36, -81.9, -81.36]


def _ortho(eye: list[float], target: list[float], up: list[float], height: float, size: int) -> dict:
    view = {"eye": eye, "target": target, "up": up, "fov_deg": None, "ortho_height": height}
    return {**view, "width": size, "height": size}


def test_cube_cut_is_one_closed_square() -> None:
    box = trimesh.creation.box(extents=[2.0, 2.0, 2.0])
    cam = _ortho([0.1, 0.2, 0.0], [0.1, 0.2, -5.0], [0.0, 1.0, 0.0], 4.0, 200)
    renderer = lineart.Renderer(box)
    cuts = near_cuts(renderer.mesh, renderer.render(cam).camera)
    assert len(cuts) == 8  # two triangles on each of the four side faces
    sil = renderer.render(cam).paths("silhouette")
    assert len(sil) == 1 and bool(sil.closed[0])
    # 50 px per unit, eye at (0.1, 0.2): the cube's sides x = -1, 1 and y = 1, -1 in pixels
    corners = np.asarray(sil.vertices)
    assert np.allclose(np.sort(np.unique(corners[:, 0].round(6))), [45.0, 145.0])
    assert np.allclose(np.sort(np.unique(corners[:, 1].round(6))), [60.0, 160.0])


def test_no_cuts_outside_the_mesh() -> None:
    renderer = lineart.Renderer(DATA / "nut.ply")
    assert len(near_cuts(renderer.mesh, renderer.render(view="iso", ortho=True, size=(64, 64)).camera)) == 0


@pytest.mark.parametrize(
    ("target", "up"),
    [
        ([81.36, -81.9, -200.0], [0.0, 1.0, 0.0]),  # straight down, through the nut's middle
        ([81.36 + 15.0, -81.9 + 10.0, -81.36 - 100.0], [0.0, 1.0, 0.0]),  # tilted
        ([81.36, -200.0, -81.36], [0.0, 0.0, 1.0]),  # from the side, along the hole's side
    ],
)
def test_ortho_eye_inside_matches_oracle(target: list[float], up: list[float]) -> None:
    path = DATA / "nut.ply"
    cam = _ortho(NUT_CENTRE, target, up, 80.0, 512)
    svg = lineart.render(path, camera=cam).svg_string()
    reference = oracle.reference_lines(oracle.load_mesh(path), cam, crease_deg=60.0)
    drawn = oracle.rasterize_lines(svg, 512, 512)
    res = oracle.compare(drawn, reference, tol=1.5)
    assert res["precision"] >= 0.98 and res["recall"] >= 0.98, res


def test_pixel_test_ignores_clipped_geometry() -> None:
    """A floor slab under a slightly tilted orthographic plan view whose image plane cuts the
    slab's bottom: the per-pixel test of lineart.lines.perceptual cast its rays from the eye's
    plane, hit the clipped sliver of the bottom face in front of the near plane on both sides
    of the cut and dropped the cut (recall 0.972 before)."""
    slab = trimesh.creation.box(extents=[100.0, 60.0, 0.3])
    wall = trimesh.creation.box(extents=[100.0, 0.1, 3.0])
    wall.apply_translation([0.0, 10.0, 1.65])
    mesh = trimesh.util.concatenate([slab, wall])
    cam = {**_ortho([0.0, 0.0, 1.5], [0.3, 0.2, -10.0], [0.0, 1.0, 0.0], 70.0, 0), "width": 1024, "height": 768}
    svg = lineart.render(mesh, camera=cam).svg_string()
    reference = oracle.reference_lines(oracle.load_mesh(mesh), cam, crease_deg=60.0)
    res = oracle.compare(oracle.rasterize_lines(svg, 1024, 768), reference, tol=1.5)
    assert res["precision"] >= 0.98 and res["recall"] >= 0.995, res


@pytest.mark.parametrize("dz", [0.0, 1e-6, -1e-3])
def test_eye_on_a_face_plane_matches_oracle(dz: float) -> None:
    """A perspective eye in (or a hair off) the plane of a plate's top face, over the plate: the
    rays deciding visibility started at the eye, so the edge-on top face, clipped by the near
    plane, still hid the cut's outline (recall 0.08 and 0.15 before for dz 0 and 1e-6)."""
    plate = trimesh.creation.box(extents=[2.0, 2.0, 0.2])
    plate.apply_translation([0.0, 0.0, 0.2])
    pad = trimesh.creation.box(extents=[1.0, 1.0, 0.2])
    pad.apply_translation([0.3, 0.3, 0.2])  # its top face is coplanar with the plate's
    mesh = trimesh.util.concatenate([plate, pad])
    cam = {"eye": [0.3, 0.9, 0.3 + dz], "target": [0.0, 0.3, -0.3], "up": [0.0, 1.0, 0.0], "fov_deg": 70.0}
    cam = {**cam, "ortho_height": None, "width": 512, "height": 512}
    svg = lineart.render(mesh, camera=cam).svg_string()
    reference = oracle.reference_lines(oracle.load_mesh(mesh), cam, crease_deg=60.0)
    res = oracle.compare(oracle.rasterize_lines(svg, 512, 512), reference, tol=1.5)
    assert reference.sum() > 300
    assert res["precision"] >= 0.98 and res["recall"] >= 0.98, res
