"""Smooth contours, suggestive contours and the light terminator (lineart.curves), on shapes
with analytic answers and against the per-pixel oracle on the shared meshes."""

from __future__ import annotations

import os
import re
import sys
from itertools import pairwise
from pathlib import Path

import numpy as np
import pytest
import trimesh

import lineart
import lineart.core.pathops as pathops
import lineart.curves.options as options
import lineart.curves.outline as outline_mod
import lineart.curves.surface as surface
import lineart.curves.visibility as cvis
import lineart.curves.zerosets as zerosets
from lineart.core.camera import Camera
from lineart.core.errors import OptionError
from lineart.core.graph import pair_nodes
from lineart.core.paths import Paths
from lineart.lines.chains import join
from lineart.mesh.io import load

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import oracle

DATA = Path(__file__).parent / "data"
R_TORUS, r_TORUS = 2.0, 0.6


def torus() -> trimesh.Trimesh:
    return trimesh.creation.torus(major_radius=R_TORUS, minor_radius=r_TORUS, major_sections=192, minor_sections=96)


def persp(eye, size=800, fov=45.0) -> Camera:
    return Camera(eye=eye, target=[0, 0, 0], up=[0, 0, 1], fov_deg=fov, ortho_height=None, width=size, height=size)


def line_layers(d) -> dict[str, int]:
    return {layer.name: len(layer.paths) for layer in d.layers if layer.kind == "lines" and len(layer.paths)}


def heightfield(A=0.5, k=1.0, per_wave=40, waves=3, Y=6.0, ny=60) -> trimesh.Trimesh:
    """z = A sin(k x) over x in [-waves pi / k, waves pi / k], y in [-Y/2, Y/2]: inflection lines
    at x = m pi / k."""
    nx = per_wave * waves
    X = waves * 2 * np.pi / k
    x = np.linspace(-X / 2, X / 2, nx + 1)
    y = np.linspace(-Y / 2, Y / 2, ny + 1)
    xx, yy = np.meshgrid(x, y, indexing="ij")
    V = np.stack([xx.ravel(), yy.ravel(), A * np.sin(k * xx).ravel()], axis=1)
    idx = np.arange((nx + 1) * (ny + 1)).reshape(nx + 1, ny + 1)
    a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    F = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    return trimesh.Trimesh(V, F, process=False)


def dist_to_polyline(points: np.ndarray, line: np.ndarray) -> np.ndarray:
    """(N,) distance (px) from points (N, 2) to a densely sampled polyline (M, 2)."""
    from scipy.spatial import cKDTree

    return cKDTree(line).query(points)[0]


# ------------------------------------------------------------------ smooth contours: analytic shapes


def test_sphere_smooth_contour_is_one_closed_chain_on_the_analytic_circle():
    sphere = trimesh.creation.icosphere(6)  # unit radius, 82k faces
    d = lineart.render(sphere, view="iso", contours="smooth")
    assert line_layers(d) == {"contour": 1}
    p = d.paths("contour")
    assert p.closed[0]
    # the outline of a unit sphere seen from distance D on the optical axis: a circle of radius
    # s R / sqrt(D^2 - R^2) about the image centre
    cam = d.camera
    D = float(np.linalg.norm(cam.eye - cam.target))
    radius = cam.scale / np.sqrt(D * D - 1.0)
    centre = np.array([cam.width / 2, cam.height / 2])
    err = np.linalg.norm(p[0] - centre, axis=1) - radius
    assert np.abs(err).max() < 0.1
    # no gaps, no skipped stretches: short steps all the way round, one turn in all
    steps = np.linalg.norm(np.diff(np.vstack([p[0], p[0][:1]]), axis=0), axis=1)
    assert steps.max() < 12.0
    assert steps.sum() == pytest.approx(2 * np.pi * radius, rel=1e-3)
    assert pathops.total_turning(p) == pytest.approx(2 * np.pi, abs=1e-6)
    # the mesh mode draws the same outline as one path of mesh edges
    m = lineart.render(sphere, view="iso")
    assert line_layers(m) == {"silhouette": 1}


def test_torus_from_above_gives_two_closed_chains_on_the_analytic_circles():
    cam = Camera([0, 0, 10], [0, 0, 0], [0, 1, 0], None, 6.0, 400, 400)
    d = lineart.render(torus(), cam, contours="smooth")
    p = d.paths("contour")
    assert line_layers(d) == {"contour": 2} and p.closed.all()
    radii = sorted(p.as_list(), key=lambda q: np.linalg.norm(q - 200, axis=1).mean())
    for q, expected in zip(radii, (R_TORUS - r_TORUS, R_TORUS + r_TORUS)):
        assert np.abs(np.linalg.norm(q - [200, 200], axis=1) - expected * cam.scale).max() < 0.1
    assert pathops.total_turning(p) == pytest.approx(4 * np.pi, abs=1e-6)


@pytest.mark.parametrize("eye", [[0, -7, 3], [3, -6, 4]])
def test_torus_contour_generator_is_two_loops_with_four_cusps(eye):
    mesh = load(torus())
    cam = persp(eye)
    segs, sign = zerosets.contour_segments(mesh, cam, surface.smooth_surface(mesh))
    px = cam.project(segs.world.reshape(-1, 3))[0].reshape(-1, 2, 2)
    loops = join(segs.node, px)
    assert len(loops) == 2 and loops.closed.all()  # before visibility: two closed curves
    # the swallowtails at the ends of the hole: four cusps, where the cusp sign changes
    lengths = np.linalg.norm(px[:, 1] - px[:, 0], axis=1)
    sg = cvis._smooth_signs(sign, segs.node, lengths, cvis.CUSP_RUN_PX)
    a, b = pair_nodes(segs.node, np.zeros(segs.node.shape, dtype=bool))
    assert int((sg[a] != sg[b]).sum()) == 4


def test_oblique_torus_smooth_contours_have_fewer_paths_and_less_jitter():
    cam = persp([0, -7, 3])
    mesh_mode = lineart.render(torus(), cam)
    smooth = lineart.render(torus(), cam, contours="smooth")
    sil, con = mesh_mode.paths("silhouette"), smooth.paths("contour")
    assert "silhouette" not in line_layers(smooth)
    # the outer outline (closed) and the two visible arcs of the hole, ending at T-junctions
    assert len(con) == 3 and con.closed.sum() == 1
    assert len(sil) >= 3 * len(con)
    assert pathops.total_turning(con) < 0.5 * pathops.total_turning(sil)
    # the same picture: every contour vertex lies within a pixel of the mesh outline
    assert dist_to_polyline(con.vertices, _dense(sil)).max() < 1.0


def _dense(paths, step: float = 0.25) -> np.ndarray:
    pts = []
    for q in paths.as_list(close=True):
        for a, b in pairwise(q):
            n = max(1, int(np.ceil(np.linalg.norm(b - a) / step)))
            pts.append(a + np.linspace(0, 1, n + 1)[:, None] * (b - a))
    return np.concatenate(pts)


def test_hidden_smooth_contours_go_to_the_hidden_layer():
    cam = persp([0, -7, 3])
    # every hidden piece kept (visible wins would trim them where they meet the visible contour)
    d = lineart.render(torus(), cam, contours="smooth", hidden=True, hidden_under_visible=True)
    mesh = load(torus())
    segs, _ = zerosets.contour_segments(mesh, cam, surface.smooth_surface(mesh))
    px = cam.project(segs.world.reshape(-1, 3))[0].reshape(-1, 2, 2)
    total = np.linalg.norm(px[:, 1] - px[:, 0], axis=1).sum()
    drawn = pathops.path_lengths(d.paths("contour")).sum() + pathops.path_lengths(d.paths("hidden")).sum()
    assert len(d.paths("hidden")) >= 2
    # every piece of the contour is drawn, visible or hidden (plus a few px of mesh outline where
    # the mesh's T-junction lies a little past the smooth one)
    both = Paths.concatenate([d.paths("contour"), d.paths("hidden")])
    keep = np.linalg.norm(px[:, 1] - px[:, 0], axis=1) > 1e-3
    assert dist_to_polyline(px[keep].mean(axis=1), _dense(both, 0.02)).max() < 0.02
    assert total <= drawn <= 1.005 * total


def test_sharp_outline_stays_the_exact_mesh_silhouette():
    cube = trimesh.creation.box()
    d = lineart.render(cube, view="iso", size=(512, 512), contours="smooth")
    outline = d.paths("contour")
    assert len(outline) == 1 and outline.closed[0] and len(outline[0]) == 6
    corners, _ = d.camera.project(cube.vertices)
    assert np.linalg.norm(outline[0][:, None] - corners[None], axis=2).min(axis=1).max() < 1e-6
    assert d.settings["contours"] == "smooth"


def test_sharp_contour_of_a_faceted_solid_is_its_mesh_silhouette():
    # every edge of a box is sharp: the piecewise-smooth contour is the mesh silhouette exactly
    box = load(trimesh.creation.box(extents=(1.0, 2.0, 3.0)))
    for eye in ([4, -5, 6], [0.3, -6, 0.2], [-5, 1, -2]):
        cam = persp(eye)
        segs, sign = zerosets.sharp_contour_segments(box, surface.smooth_surface(box), _corner_g(box, cam))
        front = lineart.lines.edges.front_facing(box, cam)
        pairs = box.edge_pairs
        silhouette = np.flatnonzero(front[pairs.f0] != front[pairs.f1])
        assert sorted(segs.edge[:, 0].tolist()) == silhouette.tolist()
        assert np.array_equal(segs.edge[:, 0], segs.edge[:, 1])
        assert np.allclose(segs.lam, [[0.0, 1.0]]) and (sign == 1).all()  # whole edges, all convex


def _corner_g(mesh, cam) -> np.ndarray:
    surf = surface.smooth_surface(mesh)
    return (surf.normals * (mesh.vertices[surf.group_vertex] - cam.eye)).sum(axis=1)[surf.corner_group]


@pytest.mark.parametrize("view", ["iso", "front", "top"])
def test_capped_cylinder_outline_is_one_contour_and_its_rims_stay_creases(view):
    # the smooth contour of the side goes on along the sharp rims: one closed outline, exactly
    # where the mesh outline is, and the rest of the rims stays in the crease layer, drawn once
    cyl = trimesh.creation.cylinder(radius=1.0, height=2.0, sections=128)
    mesh_mode = lineart.render(cyl, view=view, size=(800, 800))
    smooth = lineart.render(cyl, view=view, size=(800, 800), contours="smooth")
    outline = smooth.paths("contour")
    assert len(outline) == 1 and outline.closed[0]
    assert pathops.path_lengths(outline).sum() == pytest.approx(
        pathops.path_lengths(mesh_mode.paths("silhouette")).sum(), rel=1e-3
    )
    # within the facets' sagitta (0.1 px here) of the mesh outline
    assert dist_to_polyline(outline.vertices, _dense(mesh_mode.paths("silhouette"))).max() < 0.25
    creases = smooth.paths("crease")
    assert len(creases) == len(mesh_mode.paths("crease"))
    assert pathops.path_lengths(creases).sum() == pytest.approx(
        pathops.path_lengths(mesh_mode.paths("crease")).sum(), abs=0.5
    )
    if len(creases):  # away from its two ends the front rim lies off the outline
        inner = _dense(creases)
        far_from_ends = np.linalg.norm(inner[:, None] - creases.vertices[[0, -1]][None], axis=2).min(axis=1) > 3
        assert dist_to_polyline(inner[far_from_ends], _dense(outline)).min() > 1.0


def _strokes(px, nodes, layer=0, qi=0):
    """Synthetic visible strokes in the image plane (world = (x, y, 0))."""
    from lineart.lines.visibility import Pieces

    px = np.asarray(px, dtype=np.float64)
    n = len(px)
    world = np.concatenate([px, np.zeros((n, 2, 1))], axis=2)
    return Pieces(
        source=np.arange(n, dtype=np.int64),
        edge=np.arange(n, dtype=np.int64),
        types=np.full(n, 1, dtype=np.uint8),
        layer=np.full(n, layer, dtype=np.int8),
        lam=np.tile([[0.0, 1.0]], (n, 1)),
        world=world,
        px=px,
        qi=np.full(n, qi, dtype=np.int16),
        nodes=np.asarray(nodes, dtype=np.int64),
    )


def test_handover_bridges_join_facing_ends_only():
    # a line ending at x = 10 and the next starting 1.5 px to the side and 0.5 px on: bridged;
    # a third line turning back towards the first end, and one 4 px away: not
    s = _strokes(
        [[[0, 0], [10, 0]], [[10.5, 1.5], [30, 1.5]], [[40, 0], [50, 0]], [[60, 0], [70, 0]], [[70, 3.0], [60, 3.0]]],
        [[0, 1], [2, 3], [4, 5], [6, 7], [8, 9]],
    )
    b = outline_mod._handover_bridges(s)
    assert b.nodes.tolist() == [[1, 2]]
    assert np.allclose(b.px[0], [[10, 0], [10.5, 1.5]])
    # the parallel pair at x = 60..70 points back (a hairpin): no bridge even though 3 px apart
    assert outline_mod.BRIDGE_PX < 3.0
    chained = join(np.concatenate([s.nodes, b.nodes]), np.concatenate([s.px, b.px]))
    assert len(chained) == 4


def test_ticks_are_short_free_runs_and_specks():
    # a long line with a 1 px tick at a junction, a 1 px speck, a 1 px connector between two lines
    s = _strokes(
        [
            [[0, 0], [10, 0]],
            [[10, 0], [20, 0]],
            [[10, 0], [10, 1]],
            [[40, 0], [41, 0]],
            [[50, 0], [60, 0]],
            [[60, 0], [61, 0]],
            [[61, 0], [71, 0]],
            [[60, 0], [60, 9]],
            [[61, 0], [61, 9]],
        ],
        [[0, 1], [1, 2], [1, 3], [4, 5], [6, 7], [7, 8], [8, 9], [7, 10], [8, 11]],
    )
    assert outline_mod._ticks(s).tolist() == [False, False, True, True, False, False, False, False, False]
    eligible = np.ones(len(s), dtype=bool)
    eligible[2] = False
    assert outline_mod._ticks(s, eligible=eligible).tolist()[2:4] == [False, True]
    assert not outline_mod._ticks(s, layer=1).any()


def test_subtract_edge_intervals():
    cam = Camera(eye=[0, 0, 10], target=[0, 0, 0], up=[0, 1, 0], fov_deg=None, ortho_height=10.0, width=100, height=100)
    s = _strokes([[[0, 0], [4, 0]], [[0, 1], [4, 1]]], [[0, 1], [2, 3]])
    s.lam[1] = [1.0, 0.0]  # the second piece runs against its edge
    s.px[:] = cam.project(s.world.reshape(-1, 3))[0].reshape(-1, 2, 2)
    out = outline_mod._subtract_edge_intervals(
        cam, s, np.array([0, 0, 1]), np.array([[0.75, 1.0], [0.25, 0.5], [0.0, 0.5]]), 100
    )
    assert np.allclose(out.lam, [[0.0, 0.25], [0.5, 0.75], [0.5, 1.0]])
    assert np.allclose(out.world[:, :, 0], [[0, 1], [2, 3], [2, 0]])
    assert out.nodes.tolist() == [[0, 101], [102, 103], [104, 2]]  # cut ends new, uncut ones kept
    assert np.allclose(out.px, cam.project(out.world.reshape(-1, 3))[0].reshape(-1, 2, 2))


def test_open_surface_smooth_contours_are_drawn():
    # an open wavy sheet seen at a grazing angle: its folds are contours of an open component
    sheet = heightfield(A=1.0, waves=2, per_wave=40)
    cam = persp([14, -2, 1.5], fov=50.0)
    mesh_mode = lineart.render(sheet, cam)
    smooth = lineart.render(sheet, cam, contours="smooth")
    assert len(smooth.paths("contour")) >= 1
    assert dist_to_polyline(smooth.paths("contour").vertices, _dense(mesh_mode.paths("silhouette"))).max() < 1.5


def test_layer_order_and_settings():
    d = lineart.render(
        DATA / "blobby-shuffled.off",
        view="iso",
        size=(512, 512),
        contours="smooth",
        suggestive=True,
        terminator=True,
        hidden=True,
    )
    names = [layer.name for layer in d.layers if layer.kind == "lines"]
    assert names == ["contour", "border", "crease", "material", "intersection", "terminator", "suggestive", "hidden"]
    assert d.settings["suggestive"] == zerosets.SUGGESTIVE_THRESHOLD
    assert d.settings["terminator"] == [0.5]  # the 2-tone default threshold
    assert len(d.paths("contour")) and len(d.paths("terminator")) and len(d.paths("suggestive"))
    svg = d.svg_string()
    labels = re.findall(r'inkscape:label="([a-z-]+)"', svg)
    assert labels == [n for n in names if len(d.paths(n))]


def test_mesh_mode_is_unchanged_by_default():
    a = lineart.render(DATA / "nut.ply", view="iso", size=(400, 400))
    b = lineart.render(
        DATA / "nut.ply", view="iso", size=(400, 400), contours="mesh", suggestive=False, terminator=False
    )
    assert a.svg_string() == b.svg_string()
    assert "contours" not in a.settings


def test_curves_are_deterministic():
    kw = dict(view="iso", size=(400, 400), contours="smooth", suggestive=True, terminator=True)
    a = lineart.render(DATA / "blobby-shuffled.off", **kw).svg_string()
    b = lineart.render(DATA / "blobby-shuffled.off", **kw).svg_string()
    assert a == b


def test_options_are_validated():
    assert options.CurveOptions.build() is None
    with pytest.raises(OptionError):
        options.CurveOptions.build("wobbly")
    with pytest.raises(OptionError):
        options.CurveOptions.build(suggestive=-1.0)
    with pytest.raises(OptionError):
        options.CurveOptions.build(terminator=[1.5])
    with pytest.raises(OptionError):
        options.CurveOptions.build(terminator="dark")
    with pytest.raises(OptionError):
        lineart.render(trimesh.creation.box(), contours="fuzzy")


# ------------------------------------------------------------------ suggestive contours


def test_suggestive_contours_of_a_sinusoidal_height_field():
    # z = sin(x) / 2 seen from the +x side: kappa_r vanishes on the inflection lines x = m pi and
    # grows towards the viewer only where the slope rises towards +x (x = 2 m pi)
    cam = persp([20, -3, 20], fov=35.0)
    d = lineart.render(heightfield(), cam, suggestive=True)
    sug = d.paths("suggestive")

    def line(m, half):
        y = np.linspace(-half, half, 2401)
        return cam.project(np.stack([np.full_like(y, m * np.pi), y, np.zeros_like(y)], axis=1))[0]

    even = np.concatenate([line(m, 3.0) for m in (-2, 0, 2)])
    assert len(sug) == 3
    assert dist_to_polyline(sug.vertices, even).max() < 0.5
    for m in (-1, 1):
        assert dist_to_polyline(sug.vertices, line(m, 3.0)).min() > 20.0
    drawn = _dense(sug)
    for m in (-2, 0, 2):  # each line drawn over all of the inner part of the field
        assert dist_to_polyline(line(m, 2.5), drawn).max() < 0.5


def test_suggestive_threshold_removes_weak_lines():
    mesh = load(heightfield())
    cam = persp([20, -3, 20], fov=35.0)
    surf = surface.smooth_surface(mesh)
    weak = zerosets.suggestive_segments(mesh, cam, surf, 0.0)
    strong = zerosets.suggestive_segments(mesh, cam, surf, 100.0)
    assert len(weak) > 100 and len(strong) == 0


@pytest.mark.parametrize("eye", [[0, -7, 3], [3, -6, 4], [1, -8, 1.5]])
def test_torus_has_no_suggestive_contours_on_its_convex_half(eye):
    mesh = load(torus())
    cam = persp(eye)
    segs = zerosets.suggestive_segments(mesh, cam, surface.smooth_surface(mesh), 0.0)  # no threshold at all
    assert len(segs) > 0
    rho = np.linalg.norm(segs.world[:, :, :2], axis=2)
    assert rho.max() < R_TORUS  # only on the saddle-shaped inner half (K < 0)


def test_curvature_of_sphere_and_torus():
    s = load(trimesh.creation.icosphere(4, radius=2.0))
    c = surface.curvature(s, surface.smooth_surface(s))
    assert np.abs(c.ii[:, 0] - 0.5).max() < 0.02 and np.abs(c.ii[:, 2] - 0.5).max() < 0.02
    assert np.abs(c.ii[:, 1]).max() < 0.01
    t = load(torus())
    surf = surface.smooth_surface(t)
    c = surface.curvature(t, surf)
    K = c.ii[:, 0] * c.ii[:, 2] - c.ii[:, 1] ** 2
    p = t.vertices[surf.group_vertex]
    rho = np.linalg.norm(p[:, :2], axis=1)
    equator = np.abs(p[:, 2]) < 1e-9
    # Gaussian curvature on the equators: 1 / (r (R + r)) outside, -1 / (r (R - r)) inside
    assert K[equator & (rho > R_TORUS)].mean() == pytest.approx(1 / (r_TORUS * (R_TORUS + r_TORUS)), rel=0.01)
    assert K[equator & (rho < R_TORUS)].mean() == pytest.approx(-1 / (r_TORUS * (R_TORUS - r_TORUS)), rel=0.01)


# ------------------------------------------------------------------ terminator


@pytest.mark.parametrize("level", [0.0, 0.5])
def test_terminator_of_a_sphere_is_the_visible_part_of_the_analytic_circle(level):
    sphere = trimesh.creation.icosphere(5)
    cam = Camera([3, -4, 2], [0, 0, 0], [0, 0, 1], 30.0, None, 800, 800)
    L = np.array([1.0, 0.3, 0.5]) / np.linalg.norm([1.0, 0.3, 0.5])
    d = lineart.render(sphere, cam, terminator_levels=[level], light=L)
    term = d.paths("terminator")
    assert len(term) == 1 and not term.closed[0]  # the circle is cut where it goes round the back
    # the circle n . L = t on the unit sphere, split into its visible and hidden halves
    u = np.cross(L, [0, 0, 1])
    u /= np.linalg.norm(u)
    v = np.cross(L, u)
    a = np.linspace(0, 2 * np.pi, 40000, endpoint=False)
    circle = level * L + np.sqrt(1 - level**2) * (np.cos(a)[:, None] * u + np.sin(a)[:, None] * v)
    front = ((cam.eye - circle) * circle).sum(axis=1) > 0
    assert dist_to_polyline(term.vertices, cam.project(circle)[0]).max() < 0.3
    # only the visible part (its ends reach the mesh's outline, up to a pixel past the sphere's)
    assert dist_to_polyline(term.vertices, cam.project(circle[front])[0]).max() < 1.0
    # and all of the visible part is drawn (up to a pixel at the outline, where it turns away)
    inner = cam.project(circle[front & (((cam.eye - circle) * circle).sum(axis=1) > 0.1)])[0]
    assert dist_to_polyline(inner, _dense(term)).max() < 0.5


def test_hidden_terminator_and_suggestive_pieces_go_to_the_hidden_layer():
    sphere = trimesh.creation.icosphere(5)
    cam = Camera([3, -4, 2], [0, 0, 0], [0, 0, 1], 30.0, None, 800, 800)
    L = np.array([1.0, 0.3, 0.5]) / np.linalg.norm([1.0, 0.3, 0.5])
    shown = lineart.render(sphere, cam, terminator_levels=[0.2], light=L)
    both = lineart.render(sphere, cam, terminator_levels=[0.2], light=L, hidden=True, hidden_under_visible=True)
    assert both.paths("terminator").vertices.tolist() == shown.paths("terminator").vertices.tolist()
    # the back half of the terminator circle is in the hidden layer (no mesh line is hidden here)
    u = np.cross(L, [0, 0, 1])
    u /= np.linalg.norm(u)
    v = np.cross(L, u)
    a = np.linspace(0, 2 * np.pi, 40000, endpoint=False)
    circle = 0.2 * L + np.sqrt(1 - 0.04) * (np.cos(a)[:, None] * u + np.sin(a)[:, None] * v)
    back = cam.project(circle[((cam.eye - circle) * circle).sum(axis=1) < -0.1])[0]
    hidden = both.paths("hidden")
    assert len(hidden) >= 1
    assert dist_to_polyline(back, _dense(hidden)).max() < 0.5
    assert dist_to_polyline(hidden.vertices, cam.project(circle)[0]).max() < 0.3
    # the height field's suggestive contours (x = 0, +-2 pi) with a plate hiding the y > 0 half
    # of the one at x = 0
    cam = persp([20, -3, 20], fov=35.0)
    plate = trimesh.creation.box((1.0, 3.0, 0.05))
    plate.apply_translation(np.array([0.0, 1.6, 0.0]) + 0.45 * (cam.eye - [0.0, 1.6, 0.0]))
    scene = trimesh.util.concatenate([heightfield(), plate])
    d = lineart.render(scene, cam, suggestive=True, hidden=True)
    y = np.linspace(0.6, 2.6, 400)
    behind = cam.project(np.stack([np.zeros_like(y), y, np.zeros_like(y)], axis=1))[0]
    assert dist_to_polyline(behind, _dense(d.paths("hidden"))).max() < 0.5
    assert dist_to_polyline(behind, _dense(d.paths("suggestive"))).min() > 2.0


def test_terminator_follows_the_tone_thresholds():
    d = lineart.render(
        trimesh.creation.icosphere(4),
        view="iso",
        size=(400, 400),
        terminator=True,
        thresholds=(0.25, 0.75),
        fill_tones=False,
    )
    assert d.settings["terminator"] == [0.25, 0.75]
    assert len(d.paths("terminator")) == 2
    assert "tones" not in [layer.name for layer in d.layers]


# ------------------------------------------------------------------ the oracle on the shared meshes

SMOOTH_MESHES = ["blobby-shuffled.off", "diplodocus.off", "triceratops.off", "three_peaks.off", "yxa.glb"]
#: Meshes fine enough at 1024 px that the mesh silhouette zig-zags: the smooth contour needs a
#: fraction of the lines there. On the coarse ones (under 6k faces, triangles ~10 px wide) the
#: mesh outline hardly zig-zags and the count is set by cusps and hand-overs: still a third fewer.
FINE = {"blobby-shuffled.off", "diplodocus.off", "yxa.glb"}
LAYERS = ("silhouette", "contour", "border", "crease", "material", "intersection")


@pytest.mark.parametrize("name", SMOOTH_MESHES)
def test_smooth_contours_against_the_oracle(name):
    r = lineart.Renderer(DATA / name)
    mesh_mode = r.render(view="iso", size=(1024, 1024))
    smooth = r.render(view="iso", size=(1024, 1024), contours="smooth")
    reference = oracle.reference_lines(oracle.load_mesh(DATA / name), mesh_mode.camera.to_dict(), crease_deg=60.0)
    res = {}
    for mode, d in (("mesh", mesh_mode), ("smooth", smooth)):
        drawn = oracle.rasterize_lines(d.svg_string(), 1024, 1024, layers=LAYERS)
        res[mode] = oracle.compare(drawn, reference, tol=1.5)
    assert res["smooth"]["recall"] >= 0.98, res
    assert res["smooth"]["precision"] >= res["mesh"]["precision"] - 0.01, res
    sil, con = mesh_mode.paths("silhouette"), smooth.paths("contour")
    per_1000_mesh = 1000 * len(sil) / pathops.path_lengths(sil).sum()
    per_1000_smooth = 1000 * len(con) / pathops.path_lengths(con).sum()
    assert per_1000_smooth < (0.3 if name in FINE else 0.8) * per_1000_mesh, (per_1000_mesh, per_1000_smooth)


# ------------------------------------------------------------------ command line


def test_cli_line_type_flags(tmp_path):
    from lineart.cli import main
    from lineart.output.svg import read_metadata

    out = tmp_path / "blob.svg"
    rc = main(
        [
            "render",
            str(DATA / "blobby-shuffled.off"),
            "-o",
            str(out),
            "--size",
            "400x400",
            "-q",
            "--contours",
            "smooth",
            "--suggestive",
            "--terminator",
            "--thresholds",
            "0.3",
            "--no-tones",
        ]
    )
    assert rc == 0
    text = out.read_text()
    labels = re.findall(r'inkscape:label="([a-z-]+)"', text)
    assert labels == ["contour", "terminator", "suggestive"]
    settings = read_metadata(text)["settings"]
    assert settings["contours"] == "smooth" and settings["terminator"] == [0.3]
    assert settings["smooth_deg"] == 40.0
    rc = main(
        [
            "render",
            str(DATA / "triceratops.off"),
            "-o",
            str(out),
            "--size",
            "400x400",
            "-q",
            "--contours",
            "smooth",
            "--smooth-angle",
            "55",
        ]
    )
    assert rc == 0 and read_metadata(out.read_text())["settings"]["smooth_deg"] == 55.0


def test_cli_intersections_switch(tmp_path):
    from lineart.cli import main

    big = trimesh.creation.box(extents=[2, 2, 2])
    small = trimesh.creation.box(extents=[0.5, 1.0, 1.0])
    small.apply_translation([0, 0, 1.0])
    path = tmp_path / "boxes.stl"
    trimesh.util.concatenate([big, small]).export(path)
    on, off = tmp_path / "on.svg", tmp_path / "off.svg"
    assert main(["render", str(path), "-o", str(on), "-q"]) == 0
    assert main(["render", str(path), "-o", str(off), "-q", "--no-intersections"]) == 0
    assert 'inkscape:label="intersection"' in on.read_text()
    assert 'inkscape:label="intersection"' not in off.read_text()


def test_cli_rejects_bad_values(tmp_path, capsys):
    from lineart.cli import main

    out = tmp_path / "x.svg"
    assert main(["render", str(DATA / "nut.ply"), "-o", str(out), "--contours", "wobbly", "-q"]) == 2
    assert "lineart: error: unknown contours 'wobbly': use one of mesh, smooth" in capsys.readouterr().err
    assert main(["render", str(DATA / "nut.ply"), "-o", str(out), "--suggestive-threshold", "-1", "-q"]) == 2
    assert "lineart: error: --suggestive-threshold" in capsys.readouterr().err
    assert not out.exists()
