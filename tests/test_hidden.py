"""The hidden layer against the independent hidden-line reference, and "visible wins".

* Every shared mesh, at the acceptance test's iso camera (perspective, 1024 px) and at an
  orthographic front view (512 px): hidden-layer precision and recall >= 0.98 at 1.5 px
  against tests/hidden_oracle.py (visible wins applied on both sides), and the per-piece QI
  (``max_qi=3``) equal to the reference's sample counts on >= 99% of the samples away from
  split points and where the count is defined (the reference's ambiguous samples left out:
  edge-on faces, rays through an occluding contour, coincident sheets, grazing hits; see
  tests/hidden_oracle.py). Mesh/camera pairs that do not reach a threshold yet are marked
  ``xfail`` (strict: the mark must go once they pass) with the measured figure and the reason.
* The reference itself: sheets counted per component whatever the winding; edges behind an
  outline or in an edge-on plane, and edges behind coincident sheets, marked ambiguous.
* The sheet walk counts a sheet crossed at a grazing angle once.
* A unit cube's three hidden back edges are drawn, with their exact image length.
* A hidden edge half a pixel behind a visible one is drawn once (the visible one), in pixel and
  page output, from the API and the CLI; ``hidden_under_visible=True`` /
  ``--keep-coincident-hidden`` bring it back.
"""

from __future__ import annotations

import os
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
import trimesh

import lineart

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import hidden_oracle as ho
import oracle
from common import shared_meshes

DATA = Path(__file__).parent / "data"
TOL = 1.5
MIN_PR = 0.98
MIN_QI = 0.99
MAX_QI = 3
CAMERAS = {"iso": dict(view="iso", size=(1024, 1024)), "front-ortho": dict(view="front", ortho=True, size=(512, 512))}

#: (mesh, camera, what) -> reason, for the pairs measured below a threshold (see the report).
KNOWN: dict[tuple[str, str, str], str] = {
    ("openscad_example001.stl", "front-ortho", "limits"): (
        "0.955: hidden edges exactly behind outlines of the axis-aligned part: lineart's piece QI "
        "is off the counts at and beside the ray, 1 where they are 0 and 2, 2 where they are 0 and 1"
    ),
    ("regr01/regr01.obj", "front-ortho", "limits"): (
        "0.923: as openscad, in the stacked plates of the axis-aligned assembly: lineart 2-3 where "
        "the counts at and beside the ray are 3-8"
    ),
}

_CACHE: dict[tuple[str, str], dict] = {}


def _measure(name: str, camera: str) -> dict:
    key = (name, camera)
    if key not in _CACHE:
        renderer = lineart.Renderer(DATA / name)
        drawing = renderer.render(hidden=True, **CAMERAS[camera])
        levels = renderer.render(hidden=True, max_qi=MAX_QI, **CAMERAS[camera])
        mesh = renderer.mesh
        cam = drawing.camera.to_dict()
        ref = ho.reference(mesh.vertices, mesh.faces, mesh.face_material, cam)
        shown = oracle.reference_lines(oracle.load_mesh(DATA / name), cam)
        hid = ho.paths_ink(drawing.paths("hidden"))
        px = ref.samples.px
        pr = ho.precision_recall(hid, px[ref.hidden(shown=shown)], TOL, neutral_px=px[ref.neutral(shown=shown)])
        qa = ho.qi_agreement(ref, levels.pieces, mesh.edges, cap=MAX_QI + 1)
        ql = ho.qi_agreement(ref, levels.pieces, mesh.edges, cap=MAX_QI + 1, limits=True)
        _CACHE[key] = {
            **pr,
            "qi": qa["agreement"],
            "compared": qa["compared"],
            "ambiguous": qa["ambiguous"],
            "qi_limits": ql["agreement"],
            "limited": ql["limited"],
        }
    return _CACHE[key]


def _cases(what: str) -> list:
    out = []
    for name in shared_meshes():
        for camera in CAMERAS:
            reason = KNOWN.get((name, camera, what))
            marks = [pytest.mark.xfail(strict=True, reason=reason)] if reason else []
            out.append(pytest.param(name, camera, marks=marks, id=f"{name}-{camera}"))
    return out


@pytest.mark.parametrize("name,camera", _cases("pr"))
def test_hidden_layer_matches_reference(name: str, camera: str) -> None:
    r = _measure(name, camera)
    assert r["precision"] >= MIN_PR and r["recall"] >= MIN_PR, (
        f"{name} {camera}: hidden precision {r['precision']:.4f}, recall {r['recall']:.4f} at {TOL} px "
        f"({r['drawn_px']:.0f} ink points, {r['reference_n']:.0f} reference samples)"
    )


@pytest.mark.parametrize("name,camera", _cases("qi"))
def test_qi_levels_match_reference(name: str, camera: str) -> None:
    r = _measure(name, camera)
    assert r["compared"] > 0
    assert r["qi"] >= MIN_QI, (
        f"{name} {camera}: QI agreement {r['qi']:.4f} on {r['compared']:.0f} samples "
        f"({r['ambiguous']:.3f} left out as ambiguous)"
    )


@pytest.mark.parametrize("name,camera", _cases("limits"))
def test_qi_levels_match_limits_where_undefined(name: str, camera: str) -> None:
    """Stricter: ambiguous samples compared too, with their own count or a limit (the counts of
    the rays 0.01 px beside them)."""
    r = _measure(name, camera)
    assert r["qi_limits"] >= MIN_QI, (
        f"{name} {camera}: QI agreement with limits {r['qi_limits']:.4f} ({r['limited']:.3f} of the samples by a limit)"
    )


def test_reference_counts_sheets_of_stacked_boxes() -> None:
    """The reference itself: an edge behind two closed boxes has QI 2, whatever their winding."""
    back = trimesh.creation.box(extents=(1, 1, 1))
    front = trimesh.creation.box(extents=(3, 3, 0.2))
    front.apply_translation((0, 0, 2))
    front.invert()  # inside-out winding: still one sheet
    mid = trimesh.creation.box(extents=(3, 3, 0.2))
    mid.apply_translation((0, 0, 1))
    mesh = trimesh.util.concatenate([back, front, mid])
    cam = dict(
        eye=[0.1, 0.2, 10], target=[0.1, 0.2, 0], up=[0, 1, 0], fov_deg=None, ortho_height=4.0, width=200, height=200
    )
    ref = ho.reference(mesh.vertices, mesh.faces, np.zeros(len(mesh.faces), dtype=np.int64), cam)
    s = ref.samples
    # samples on the small box's front square (z = 0.5): behind both plates
    on_back = np.abs(s.point[:, 2] - 0.5) < 1e-9
    assert on_back.sum() > 100
    assert set(np.unique(s.qi[on_back]).tolist()) == {2}


def _ortho_down(extent: float, size: int = 200) -> dict:
    """Orthographic camera looking down -z over ``extent`` world units."""
    return dict(
        eye=[0.0, 0.0, 10.0],
        target=[0.0, 0.0, 0.0],
        up=[0.0, 1.0, 0.0],
        fov_deg=None,
        ortho_height=extent,
        width=size,
        height=size,
    )


def test_reference_marks_edges_behind_outlines_and_in_edge_on_planes_ambiguous() -> None:
    """A cube seen face-on: its back square lies exactly behind the front outline (on a contour)
    and its four side walls are edge-on; the front square of a small box well inside the outline,
    behind the cube, has a well-defined count (1)."""
    cube = trimesh.creation.box(extents=(2, 2, 2))
    small = trimesh.creation.box(extents=(0.5, 0.5, 0.5))
    small.apply_translation((0.2, 0.1, -3))
    mesh = trimesh.util.concatenate([cube, small])
    ref = ho.reference(mesh.vertices, mesh.faces, np.zeros(len(mesh.faces), dtype=np.int64), _ortho_down(6.0))
    s = ref.samples
    back = (np.abs(s.point[:, 2] + 1) < 1e-9) & (np.abs(s.point[:, :2]).max(axis=1) > 1 - 1e-9)
    assert back.sum() > 100 and s.ambiguous[back].all()
    inner = np.abs(s.point[:, 2] + 2.75) < 1e-9  # the small box's front square
    assert inner.sum() > 100
    assert not s.ambiguous[inner].any() and set(np.unique(s.qi[inner]).tolist()) == {1}
    # the front square: visible and well defined
    front = np.abs(s.point[:, 2] - 1) < 1e-9
    assert not s.ambiguous[front].any() and (s.qi[front] == 0).all()


def test_reference_marks_coincident_sheets_ambiguous() -> None:
    """A plate in front of a box's top square counts once; the same plate duplicated in place
    (two sheets at one depth sharing no vertex) leaves the count to a convention: ambiguous."""
    box = trimesh.creation.box(extents=(1, 1, 1))
    plate = trimesh.creation.box(extents=(3, 3, 0.2))
    plate.apply_translation((0, 0, 2))
    cam = _ortho_down(4.0)
    for copies, qi, amb in ((1, {1}, False), (2, None, True)):
        mesh = trimesh.util.concatenate([box] + [plate.copy() for _ in range(copies)])
        ref = ho.reference(mesh.vertices, mesh.faces, np.zeros(len(mesh.faces), dtype=np.int64), cam)
        s = ref.samples
        top = np.abs(s.point[:, 2] - 0.5) < 1e-9  # the box's top square
        assert top.sum() > 100
        assert s.ambiguous[top].all() == amb and s.ambiguous[top].any() == amb
        if qi is not None:
            assert set(np.unique(s.qi[top]).tolist()) == qi


@pytest.mark.parametrize("angle_deg", [0.3, 1.0, 2.0])
def test_sheet_at_grazing_angle_counts_once(angle_deg: float) -> None:
    """A ray crossing one sheet at a grazing angle meets it once: the sheet walk does not count
    the float32 re-hit of the face just behind its step (it did on 1-30% of such rays)."""
    from lineart.lines.visibility import count_sheets

    rng = np.random.default_rng(2)
    n = np.array([0.3, 0.9, 0.31]) / np.linalg.norm([0.3, 0.9, 0.31])
    u = np.cross(n, [0.0, 0.0, 1.0])
    u /= np.linalg.norm(u)
    w = np.cross(n, u)
    shift = np.array([3.1, -2.7, 1.3])
    sheet = [2.0 * (sx * u + sy * w) + shift for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    far = [[40.0, 40.0, 30.0], [41.0, 40.0, 30.0], [40.0, 41.0, 30.0]]  # moves the model's centre away
    renderer = lineart.Renderer(
        trimesh.Trimesh(np.array(sheet + far), [[0, 1, 2], [0, 2, 3], [4, 5, 6]], process=False)
    )
    m = 20000
    target = rng.uniform(-1.5, 1.5, (m, 1)) * u + rng.uniform(-1.5, 1.5, (m, 1)) * w + shift
    ang = np.radians(angle_deg)
    d = np.tile(np.cos(ang) * w - np.sin(ang) * n, (m, 1))
    none = lambda idx, face, t: np.zeros(len(idx), dtype=bool)  # noqa: E731
    qi = count_sheets(renderer.mesh, renderer.occluder, target - 30.0 * d, d, np.full(m, 31.0), 3, none)
    assert (qi == 1).all(), np.bincount(qi)


def _cube_drawing(**kw) -> lineart.Drawing:
    cube = trimesh.creation.box(extents=(1, 1, 1))
    return lineart.render(cube, view="iso", size=(400, 400), hidden=True, **kw)


def test_cube_hidden_back_edges_drawn() -> None:
    kept = _cube_drawing(hidden_under_visible=True)
    cam = kept.camera
    # the hidden vertex: the cube corner farthest from the eye; its three edges are hidden
    corners = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)])
    far = corners[np.argmax(np.linalg.norm(corners - cam.eye, axis=1))]
    ends = far + np.eye(3) * -np.sign(far) * 1.0
    p0, _ = cam.project(far[None])
    p1, _ = cam.project(ends)
    expected = float(np.linalg.norm(p1 - p0, axis=1).sum())
    hidden = kept.paths("hidden")
    assert hidden.length() == pytest.approx(expected, rel=1e-9)
    pts = np.concatenate(hidden.as_list())
    assert np.min(np.linalg.norm(pts - p0, axis=1)) < 1e-6  # they meet at the hidden corner
    # visible wins trims only the ends, where they meet the visible outline's corners
    drawn = _cube_drawing()
    length = drawn.paths("hidden").length()
    assert 0.9 * expected < length < expected
    assert len(drawn.paths("hidden")) >= 1


def _frustum(inset: float) -> trimesh.Trimesh:
    """A square frustum along z: front square side 2 at z = +1, back square side 2 - 2 inset at
    z = -1 (its edges ``inset`` inside the front ones)."""
    a, b = 1.0, 1.0 - inset
    v = np.array(
        [[-a, -a, 1], [a, -a, 1], [a, a, 1], [-a, a, 1], [-b, -b, -1], [b, -b, -1], [b, b, -1], [-b, b, -1]],
        dtype=float,
    )
    quads = [(0, 1, 2, 3), (7, 6, 5, 4), (0, 4, 5, 1), (1, 5, 6, 2), (2, 6, 7, 3), (3, 7, 4, 0)]
    f = [(q[0], q[1], q[2]) for q in quads] + [(q[0], q[2], q[3]) for q in quads]
    return trimesh.Trimesh(v, f, process=False)


#: Orthographic camera looking down -z at 100 px per unit: the frustum's back edges lie 0.5 px
#: inside its front outline.
FRONT_CAM = dict(
    eye=[0.0, 0.0, 10.0],
    target=[0.0, 0.0, 0.0],
    up=[0.0, 1.0, 0.0],
    fov_deg=None,
    ortho_height=3.0,
    width=300,
    height=300,
)


def _layer_shapes(svg: str, label: str) -> int:
    root = ET.fromstring(svg)
    ns = "{http://www.inkscape.org/namespaces/inkscape}label"
    return sum(
        len([e for e in g.iter() if e.tag.rsplit("}", 1)[-1] in ("path", "polyline", "line")])
        for g in root.iter()
        if g.get(ns) == label
    )


def test_coincident_hidden_edge_draws_once() -> None:
    mesh = _frustum(0.005)  # 0.5 px
    d = lineart.render(mesh, camera=FRONT_CAM, hidden=True)
    assert d.paths("silhouette").length() == pytest.approx(800.0, rel=1e-9)  # the front square
    assert len(d.paths("hidden")) == 0 and d.paths("hidden").length() == 0.0
    kept = lineart.render(mesh, camera=FRONT_CAM, hidden=True, hidden_under_visible=True)
    back = 4 * 2 * (1 - 0.005) * 100.0
    side = 4 * 0.005 * np.sqrt(2) * 100.0  # the four slanted edges, 0.7 px each in the image
    assert kept.paths("hidden").length() == pytest.approx(back + side, rel=1e-9)
    assert kept.settings.get("hidden_under_visible") is True
    # page mode: the rule was applied in pixels, the page output has no hidden strokes either
    assert _layer_shapes(d.svg_string(page="A4"), "hidden") == 0
    assert _layer_shapes(kept.svg_string(page="A4"), "hidden") > 0
    assert _layer_shapes(d.svg_string(), "silhouette") > 0
    # hidden edges well behind the outline (10 px inside) are still drawn: the back square whole,
    # the slanted edges (14.1 px) less their last 1.5-2 px at the visible corners
    far = lineart.render(_frustum(0.1), camera=FRONT_CAM, hidden=True)
    slanted = 0.1 * np.sqrt(2) * 100.0
    assert 720.0 + 4 * (slanted - 2.0) <= far.paths("hidden").length() <= 720.0 + 4 * (slanted - 1.5)


def test_cli_keep_coincident_hidden(tmp_path: Path) -> None:
    from lineart.cli import main

    mesh = tmp_path / "frustum.ply"
    _frustum(0.005).export(mesh)
    cam = tmp_path / "cam.json"
    lineart.Camera.from_dict(FRONT_CAM).save(cam)
    plain, keep = tmp_path / "plain.svg", tmp_path / "keep.svg"
    assert main(["render", str(mesh), "-o", str(plain), "--camera", str(cam), "--hidden", "-q"]) == 0
    assert (
        main(["render", str(mesh), "-o", str(keep), "--camera", str(cam), "--hidden", "--keep-coincident-hidden", "-q"])
        == 0
    )
    assert _layer_shapes(plain.read_text(), "hidden") == 0
    assert _layer_shapes(keep.read_text(), "hidden") > 0
    assert (
        main(
            [
                "render",
                str(mesh),
                "-o",
                str(tmp_path / "page.svg"),
                "--camera",
                str(cam),
                "--hidden",
                "--page",
                "A4",
                "-q",
            ]
        )
        == 0
    )
    assert _layer_shapes((tmp_path / "page.svg").read_text(), "hidden") == 0


def test_hidden_mask_leaves_out_perceptual_types() -> None:
    from lineart.lines.edges import EdgeType
    from lineart.lines.hidden import hidden_mask

    qi = np.array([0, 1, 1, 1, 2, 5])
    types = np.array(
        [
            int(EdgeType.CREASE),
            int(EdgeType.FOLD),
            int(EdgeType.BEVEL),
            int(EdgeType.FOLD | EdgeType.SILHOUETTE),
            int(EdgeType.INTERSECTION),
            int(EdgeType.BORDER),
        ]
    )
    assert hidden_mask(qi, types).tolist() == [False, False, False, True, True, True]
    assert hidden_mask(qi, types, max_qi=2).tolist() == [False, False, False, True, True, False]


def test_visible_wins_interpolates_vertex_attributes_where_it_cuts() -> None:
    from lineart.core.paths import Paths
    from lineart.lines.hidden import VISIBLE_WINS_PX, visible_wins

    hidden = Paths(
        np.array([[0.0, 0.0], [10.0, 0.0]]),
        np.array([0, 2]),
        np.array([False]),
        {"depth": np.array([1.0, 3.0]), "outer": np.array([False, False])},
    )
    visible = Paths(np.array([[5.0, -4.0], [5.0, 4.0]]), np.array([0, 2]), np.array([False]))
    for perspective in (True, False):
        out = visible_wins(hidden, [visible], perspective=perspective)
        assert len(out) == 2 and set(out.attrs) == {"depth", "outer"} and not out.attrs["outer"].any()
        x = out.vertices[:, 0]
        t = x / 10.0
        want = 1.0 / (1.0 + t * (1.0 / 3.0 - 1.0)) if perspective else 1.0 + 2.0 * t
        assert np.allclose(out.attrs["depth"], want, rtol=1e-12)
        assert (
            x.min() == 0.0 and x.max() == 10.0 and np.all(np.abs(x[(x > 0) & (x < 10)] - 5.0) >= VISIBLE_WINS_PX - 0.5)
        )


def test_hidden_non_manifold_junction_drawn() -> None:
    """A fin standing on the diagonal of a flat square plate, seen from below through a bigger
    plate: the diagonal, a junction of three faces, is hidden. The wedge the eye looks into is
    the flat plate (no crease), so lineart left the junction out, while a junction of 3+ faces
    is a line wherever it is hidden (tests/hidden_oracle.py: non-manifold edges are always
    features)."""
    v = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0], [0, 0, 0.8]], dtype=float)
    below = np.array([[-3, -3, -0.5], [3, -3, -0.5], [3, 3, -0.5], [-3, 3, -0.5]], dtype=float)
    v = np.concatenate([v, below])
    # plate (two faces on the diagonal 0-2), fin, the plate below
    f = np.array([[0, 1, 2], [0, 2, 3], [0, 2, 4], [5, 6, 7], [5, 7, 8]])
    mesh = trimesh.Trimesh(v, f, process=False)
    cam = {"eye": [0.3, -0.4, -5.0], "target": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0], "fov_deg": 40.0}
    cam = {**cam, "ortho_height": None, "width": 400, "height": 400}
    renderer = lineart.Renderer(mesh)
    drawing = renderer.render(cam, hidden=True, hidden_under_visible=True)
    p, _ = drawing.camera.project(v[[0, 2]])
    pts = ho.paths_ink(drawing.paths("hidden"))
    along = p[0] + np.linspace(0.0, 1.0, 101)[:, None] * (p[1] - p[0])
    assert ho.near_fraction(along, pts, 0.5) == 1.0  # the whole diagonal, in the hidden layer
    m = renderer.mesh
    ref = ho.reference(m.vertices, m.faces, m.face_material, drawing.camera.to_dict())
    pr = ho.precision_recall(pts, ref.samples.px[ref.hidden(visible_wins=False)], TOL)
    assert pr["precision"] >= MIN_PR and pr["recall"] >= MIN_PR, pr
