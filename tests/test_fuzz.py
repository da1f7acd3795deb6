"""Property-based tests (hypothesis): random meshes, random cameras, mutated files (issue 6).

For random small meshes (triangle soups, convex hulls of random points, random boxes with random
transforms, at random scales and far from the origin) seen by random cameras (perspective and
orthographic, outside, close, inside the mesh):

* :func:`lineart.render` raises nothing but :class:`lineart.LineartError`;
* the SVG parses (lxml) and every coordinate is finite and inside the view box;
* every visible line is confirmed visible by dense samples cast as rays through trimesh's pure
  numpy intersector (``trimesh.ray.ray_triangle``, not Embree): no sample lies behind a surface by
  more than the grazing allowance (1e-4 of the model size plus 2.5 pixel footprints).

Mutated mesh files (truncated, bytes flipped, garbage inserted, wrong extension) load into a mesh
or raise a :class:`lineart.LineartError`, within a time limit.

The examples are derandomized (the same ones on every run, so the suite is deterministic);
``LINEART_FUZZ_EXAMPLES=N`` runs N random examples per property instead.
"""

from __future__ import annotations

import os
import re
import signal
from contextlib import contextmanager
from itertools import pairwise
from pathlib import Path

import numpy as np
import pytest
import trimesh
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from lxml import etree
from trimesh.ray.ray_triangle import RayMeshIntersector

import lineart
from lineart.core.camera import Camera
from lineart.core.errors import LineartError

_N = int(os.environ.get("LINEART_FUZZ_EXAMPLES", "0"))
FUZZ = settings(
    max_examples=_N or 50,
    deadline=None,
    derandomize=not _N,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
SVG = "{http://www.w3.org/2000/svg}"


class Hang(BaseException):
    """Raised by the alarm (a BaseException: no ``except Exception`` in the code swallows it)."""


@contextmanager
def time_limit(seconds: int):
    def on_alarm(signum, frame):
        raise Hang(f"no answer within {seconds} s")

    old = signal.signal(signal.SIGALRM, on_alarm)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


# ====================================================================== random meshes and cameras


def _rotation(rng: np.random.Generator) -> np.ndarray:
    return trimesh.transformations.random_rotation_matrix(rand=rng.random(3))


@st.composite
def soups(draw) -> trimesh.Trimesh:
    """1-24 random triangles, free or sharing vertices from a small pool (degenerate ones too)."""
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    n = draw(st.integers(1, 24))
    if draw(st.booleans()):
        v = rng.uniform(-1, 1, (3 * n, 3))
        f = np.arange(3 * n).reshape(n, 3)
    else:
        v = rng.uniform(-1, 1, (max(3, n // 2 + 2), 3))
        f = rng.integers(0, len(v), (n, 3))
    return trimesh.Trimesh(v, f, process=False)


@st.composite
def hulls(draw) -> trimesh.Trimesh:
    """The convex hull of 4-40 random points (a closed mesh), stretched at random."""
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    n = draw(st.integers(4, 40))
    pts = rng.normal(size=(n, 3)) * rng.uniform(0.1, 2.0, 3)
    return trimesh.convex.convex_hull(pts)


@st.composite
def boxes(draw) -> trimesh.Trimesh:
    """1-4 boxes of random sizes, rotations and positions in one mesh (they may interpenetrate)."""
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    parts = []
    for _ in range(draw(st.integers(1, 4))):
        b = trimesh.creation.box(extents=rng.uniform(0.05, 2.0, 3))
        T = _rotation(rng)
        T[:3, 3] = rng.uniform(-1, 1, 3)
        b.apply_transform(T)
        parts.append(b)
    return trimesh.util.concatenate(parts)


@st.composite
def placed(draw, meshes) -> trimesh.Trimesh:
    """A mesh from ``meshes`` scaled by 10^[-6, 6] and moved up to 10^6 of its size away."""
    m = draw(meshes)
    scale = 10.0 ** draw(st.floats(-6, 6))
    far = draw(st.sampled_from([0.0, 0.0, 1e2, 1e4, 1e6]))
    offset = scale * far * np.asarray(draw(st.tuples(*[st.floats(-1, 1)] * 3)))
    return trimesh.Trimesh(m.vertices * scale + offset, m.faces, process=False)


@st.composite
def cameras(draw, mesh: trimesh.Trimesh) -> Camera:
    """A camera looking at the mesh from a random direction and distance (0.05 to 8 bounding
    radii from a target near its centre: outside, close, inside), perspective or orthographic,
    with a random up vector and image size."""
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    lo, hi = mesh.vertices.min(axis=0), mesh.vertices.max(axis=0)
    centre = (lo + hi) / 2
    radius = max(float(np.linalg.norm(hi - lo)) / 2, 1e-300)
    target = centre + radius * draw(st.floats(0, 0.6)) * rng.normal(size=3)
    direction = rng.normal(size=3)
    direction /= np.linalg.norm(direction)
    eye = target + direction * radius * draw(st.sampled_from([0.05, 0.4, 1.2, 1.6, 2.5, 4.0, 8.0]))
    up = rng.normal(size=3)
    w, h = draw(st.integers(16, 480)), draw(st.integers(16, 480))
    if draw(st.booleans()):
        fov, ortho = draw(st.floats(5.0, 150.0)), None
    else:
        fov, ortho = None, radius * draw(st.floats(0.2, 6.0))
    return Camera(
        eye=tuple(eye), target=tuple(target), up=tuple(up), fov_deg=fov, ortho_height=ortho, width=w, height=h
    )


options = st.fixed_dictionaries(
    {"crease_deg": st.floats(0.0, 180.0), "hidden": st.booleans(), "perceptual": st.booleans()}
)


# ====================================================================== the properties


def _svg_in_view(text: str, cam: Camera) -> int:
    """The SVG parses; every path coordinate is finite and inside the view box. Returns the count."""
    root = etree.fromstring(text.encode())
    assert root.get("viewBox") == f"0 0 {cam.width} {cam.height}"
    nums = []
    for p in root.iter(f"{SVG}path"):
        nums += re.findall(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|nan|inf", p.get("d"), re.IGNORECASE)
    xy = np.array([float(x) for x in nums]).reshape(-1, 2)
    assert np.isfinite(xy).all()
    assert (xy >= -1e-3).all() and (xy[:, 0] <= cam.width + 1e-3).all() and (xy[:, 1] <= cam.height + 1e-3).all()
    assert lineart.output.svg.read_metadata(text)["camera"] == cam.to_dict()
    return len(xy)


def _samples(drawing) -> np.ndarray:
    """(S, 2) pixel samples along every visible mesh-edge line, about every pixel, away from the
    segment ends (where visibility may change)."""
    out = [np.zeros((0, 2))]
    for layer in drawing.layers:
        if layer.kind != "lines" or layer.name in ("hidden", "intersection"):
            continue  # intersection curves lie on no mesh edge (the depth below is that of edges)
        p = layer.paths
        for i in range(len(p)):
            poly = p[i] if not p.closed[i] else np.vstack([p[i], p[i][:1]])
            for a, b in pairwise(poly):
                k = int(min(64, max(3, np.linalg.norm(b - a))))
                t = np.linspace(0.05, 0.95, k)
                out.append(a + t[:, None] * (b - a))
    px = np.concatenate(out)
    return px[:: max(1, -(-len(px) // 1500))]  # at most 1500, spread over every line


def _crosses_near_plane(mesh: lineart.Mesh, cam: Camera) -> bool:
    """Some face reaches from behind the eye to (close to) the near plane: its clipped image
    has a boundary no mesh edge makes (see ``test_ortho_camera_inside_a_mesh_splits_at_the_near_plane``)."""
    z = cam.camera_coords(mesh.vertices)[:, 2][mesh.faces]
    return bool(((z.min(axis=1) < 2e-4 * mesh.scale) & (z.max(axis=1) > 0)).any())


#: Depth allowance (pixel footprints) behind a face that shares a vertex with the line: the
#: pipeline ignores such faces within 2 footprints (grazing hits at silhouettes), deciding a piece
#: that relied on it per pixel-long sub-piece (see
#: ``test_line_diving_behind_a_face_at_its_end_vertex_is_hidden_where_deeper_than_the_allowance``).
END_VERTEX_FOOTPRINTS = 3.0


def _check_visible_by_rays(drawing, mesh: lineart.Mesh, cam: Camera, record: bool = True) -> tuple[int, int]:
    """No visible sample lies behind a surface (trimesh's ray test) by more than the grazing
    allowance: 1e-4 of the model size plus 2.5 pixel footprints in depth (``END_VERTEX_FOOTPRINTS``
    behind a face sharing a vertex with the line), or 1 px in the image (a sample counts as
    hidden only when the rays 1 px around it are all blocked too).
    Returns (samples checked, samples on no mesh edge). ``record``: note hypothesis events."""
    px = _samples(drawing)
    if len(px) == 0:
        return 0, 0
    # everything in a frame centred on the model and scaled to its size: trimesh's ray test has
    # absolute tolerances; a similarity transform changes no ray's order of hits
    c, s = (mesh.bounds[0] + mesh.bounds[1]) / 2, mesh.scale
    V = (mesh.vertices - c) / s
    eye, f = (cam.eye - c) / s, cam.forward
    intersector = RayMeshIntersector(trimesh.Trimesh(V, mesh.faces, process=False))

    def rays(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        o, d = cam.pixel_rays(q)
        return (o - c) / s, d

    def first_hit(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N,) distance along the ray to the first surface, model units (inf: none), and the
        (N,) face hit there (-1: none)."""
        o, d = rays(q)
        tri, ray, loc = intersector.intersects_id(o, d, multiple_hits=True, return_locations=True)
        first, face = np.full(len(q), np.inf), np.full(len(q), -1)
        th = ((loc - o[ray]) * d[ray]).sum(1) if len(ray) else np.zeros(0)
        order = np.lexsort((th, ray))  # per ray, nearest first
        tri, ray, th = tri[order], ray[order], th[order]
        keep = th > 0
        tri, ray, th = tri[keep], ray[keep], th[keep]
        lead = np.ones(len(ray), dtype=bool)
        lead[1:] = ray[1:] != ray[:-1]
        first[ray[lead]], face[ray[lead]] = th[lead], tri[lead]
        return first, face

    o, d = rays(px)
    # the mesh edges, clipped to a tiny positive depth, projected with the camera's own formulas
    E = V[mesh.edges]
    za, zb = (E[:, 0] - eye) @ f, (E[:, 1] - eye) @ f
    eps = 1e-7
    ok = (za > eps) | (zb > eps)
    E, za, zb, edge_id = E[ok], za[ok], zb[ok], np.flatnonzero(ok)
    with np.errstate(divide="ignore", invalid="ignore"):
        lam_a = np.where(za > eps, 0.0, (eps - za) / (zb - za))
        lam_b = np.where(zb > eps, 1.0, (eps - za) / (zb - za))
    A = E[:, 0] + lam_a[:, None] * (E[:, 1] - E[:, 0])
    B = E[:, 0] + lam_b[:, None] * (E[:, 1] - E[:, 0])
    pa, _ = cam.project(A * s + c)
    pb, _ = cam.project(B * s + c)
    zA, zB = (A - eye) @ f, (B - eye) @ f
    # which edges pass under each sample (within 0.05 px) and where
    ab = pb - pa
    t = ((px[:, None] - pa[None]) * ab[None]).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-300)[None]
    t = np.clip(t, 0, 1)
    dist = np.linalg.norm(pa[None] + t[..., None] * ab[None] - px[:, None], axis=-1)
    under = dist < 0.05
    # image parameter -> parameter along the 3D edge (perspective-correct)
    mu = t
    lam = mu * zA[None] / np.maximum((1 - mu) * zB[None] + mu * zA[None], 1e-300) if cam.perspective else mu
    P = A[None] + lam[..., None] * (B - A)[None]
    depth_all = ((P - o[:, None]) * d[:, None]).sum(-1)  # along the ray, model units
    masked = np.where(under, depth_all, np.inf)
    nearest = masked.argmin(axis=1)  # the nearest edge point under the sample
    depth = masked[np.arange(len(px)), nearest]
    on_edge = np.isfinite(depth)
    foot = depth / cam.scale if cam.perspective else np.full(len(px), 1.0 / (cam.scale * s))  # model units
    tol = 1e-4 + 2.5 * foot
    first, face = first_hit(px)
    behind = on_edge & (first < depth - tol)
    if behind.any():  # blocked by a face around the line's end vertex, within its allowance?
        idx = np.flatnonzero(behind)
        ends = mesh.edges[edge_id[nearest[idx]]]
        shares = (mesh.faces[face[idx]][:, :, None] == ends[:, None, :]).any(axis=(1, 2))
        grazing = shares & (first[idx] >= depth[idx] - 1e-4 - END_VERTEX_FOOTPRINTS * foot[idx])
        if grazing.any() and record:
            event("line behind a face around its end vertex, within the allowance")
        behind[idx[grazing]] = False
    if behind.any():  # blocked all around, 1 px away in 8 directions?
        idx = np.flatnonzero(behind)
        ring = np.array([[np.cos(a), np.sin(a)] for a in np.arange(8) * np.pi / 4])
        around = first_hit((px[idx, None] + ring[None]).reshape(-1, 2))[0].reshape(len(idx), 8)
        behind[idx] = (around < (depth[idx] - tol[idx])[:, None]).all(axis=1)
    assert not behind.any(), (
        f"{int(behind.sum())} of {int(on_edge.sum())} visible samples lie behind a surface, e.g. at pixel "
        f"{px[behind][0]} by {float(depth[behind][0] - first[behind][0]):.3g} model sizes"
    )
    return int(on_edge.sum()), int((~on_edge).sum())


def _drawn_in_view(drawing, cam: Camera) -> None:
    """Every layer's coordinates are finite and inside the image; the SVG parses and stays in
    its view box (hypothesis event: empty or not)."""
    for layer in drawing.layers:
        v = layer.paths.vertices
        assert np.isfinite(v).all()
        assert (v >= -1e-6).all() and (v[:, 0] <= cam.width + 1e-6).all() and (v[:, 1] <= cam.height + 1e-6).all()
    n = _svg_in_view(drawing.svg_string(), cam)
    event("drawn: empty" if n == 0 else "drawn: lines")


def _render_and_check(tm: trimesh.Trimesh, cam: Camera, opts: dict) -> None:
    with time_limit(120):
        try:
            renderer = lineart.Renderer(tm)
            drawing = renderer.render(cam, **opts)
        except LineartError as exc:
            event(f"refused: {type(exc).__name__}")
            return
        _drawn_in_view(drawing, cam)
        if all(len(layer.paths) == 0 for layer in drawing.layers):
            assert "nothing of the mesh is visible" in drawing.warnings[-1]
        if _crosses_near_plane(renderer.mesh, cam):
            event("ray check skipped: a face crosses the near plane")
            return
        checked, off_edge = _check_visible_by_rays(drawing, renderer.mesh, cam)
        if checked:
            event("visible samples confirmed by rays")
        total = checked + off_edge
        assert off_edge <= max(3, 0.2 * total), f"{off_edge} of {total} samples lie on no mesh edge"


@FUZZ
@given(data=st.data(), mesh=placed(soups()), opts=options)
def test_random_soups(data, mesh, opts):
    _render_and_check(mesh, data.draw(cameras(mesh)), opts)


@FUZZ
@given(data=st.data(), mesh=placed(hulls()), opts=options)
def test_random_convex_hulls(data, mesh, opts):
    _render_and_check(mesh, data.draw(cameras(mesh)), opts)


@FUZZ
@given(data=st.data(), mesh=placed(boxes()), opts=options)
def test_random_boxes(data, mesh, opts):
    _render_and_check(mesh, data.draw(cameras(mesh)), opts)


# ====================================================================== mutated files

_SEED_MESH = trimesh.creation.icosphere(1)
_SEED_MESH.apply_translation([0.3, -0.2, 0.1])
FORMATS = {
    "stl": _SEED_MESH.export(file_type="stl"),
    "stl_ascii": trimesh.exchange.stl.export_stl_ascii(_SEED_MESH).encode(),
    "ply": _SEED_MESH.export(file_type="ply"),
    "ply_ascii": _SEED_MESH.export(file_type="ply", encoding="ascii"),
    "obj": _SEED_MESH.export(file_type="obj").encode(),
    "off": _SEED_MESH.export(file_type="off").encode(),
    "glb": trimesh.Scene(_SEED_MESH).export(file_type="glb"),
}
EXTENSIONS = ["stl", "ply", "obj", "off", "glb", "gltf"]


@st.composite
def mutated_files(draw) -> tuple[str, bytes]:
    """A valid small mesh file, then 1-3 mutations: truncate, overwrite bytes, insert or delete
    a run of bytes, or replace a number by an extreme one; sometimes behind another extension."""
    fmt = draw(st.sampled_from(sorted(FORMATS)))
    data = bytearray(FORMATS[fmt])
    for _ in range(draw(st.integers(1, 3))):
        op = draw(st.sampled_from(["truncate", "overwrite", "insert", "delete", "number", "number", "number"]))
        pos = draw(st.integers(0, max(0, len(data) - 1)))
        if op == "truncate":
            del data[pos:]
        elif op == "overwrite":
            chunk = draw(st.binary(min_size=1, max_size=16))
            data[pos : pos + len(chunk)] = chunk
        elif op == "insert":
            data[pos:pos] = draw(st.binary(min_size=1, max_size=64))
        elif op == "delete":
            del data[pos : pos + draw(st.integers(1, 64))]
        else:  # an extreme value in place of the next number (text formats) or 8 bytes (binary)
            extreme = draw(
                st.sampled_from(
                    [b"1e308", b"-1e308", b"1e-320", b"nan", b"inf", b"99999999999", b"-1", b"4294967295", b"0"]
                )
            )
            m = re.compile(rb"-?\d+(\.\d+)?(e[-+]?\d+)?").search(bytes(data), pos)
            if m:
                data[m.start() : m.end()] = extreme
            else:
                data[pos : pos + len(extreme)] = extreme
    ext = fmt.split("_")[0]
    if draw(st.integers(0, 4)) == 0:
        ext = draw(st.sampled_from(EXTENSIONS))
    return ext, bytes(data)


@FUZZ
@given(case=mutated_files())
def test_mutated_files_load_or_refuse(tmp_path_factory, case):
    """Every mutated file loads (and then draws a valid SVG) or raises a LineartError, in time."""
    ext, data = case
    path = tmp_path_factory.mktemp("fuzz") / f"mutated.{ext}"
    path.write_bytes(data)
    with time_limit(60):
        try:
            renderer = lineart.Renderer(path)
        except LineartError as exc:
            # loading or refusing are both fine here, so no pytest.raises: the refusal's message is checked
            assert str(exc).startswith(str(path)) or str(exc).startswith(path.name), str(exc)  # noqa: PT017
            assert "\n" not in str(exc)  # noqa: PT017
            event(f"refused: {type(exc).__name__}")
            return
        event("loaded")
        mesh = renderer.mesh
        assert np.isfinite(mesh.vertices).all() and mesh.n_faces > 0
        try:
            drawing = renderer.render(size=(96, 96))
        except LineartError as exc:
            event(f"render refused: {type(exc).__name__}")
            return
        _svg_in_view(drawing.svg_string(), drawing.camera)


# ====================================================================== random cameras on a real mesh


@FUZZ
@given(data=st.data())
def test_random_cameras_on_a_real_mesh(data):
    """Any camera around, near or inside a real closed mesh: only LineartError, valid SVG,
    visible lines confirmed by rays."""
    mesh = _nut()
    tm = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
    cam = data.draw(cameras(tm))
    opts = data.draw(options)
    with time_limit(120):
        try:
            drawing = _nut_renderer().render(cam, **opts)
        except LineartError as exc:
            event(f"refused: {type(exc).__name__}")
            return
        n = _svg_in_view(drawing.svg_string(), cam)
        event("drawn: empty" if n == 0 else "drawn: lines")
        if _crosses_near_plane(mesh, cam):
            event("ray check skipped: a face crosses the near plane")
            return
        _check_visible_by_rays(drawing, mesh, cam)


curve_options = st.fixed_dictionaries(
    {
        "crease_deg": st.floats(0.0, 180.0),
        "hidden": st.booleans(),
        "suggestive": st.booleans(),
        "terminator": st.booleans(),
        "max_qi": st.sampled_from([None, 0, 1, 2]),
    }
)


@FUZZ
@given(data=st.data())
def test_random_cameras_with_smooth_curves(data):
    """Smooth contours, suggestive contours and the terminator from any camera: only
    LineartError, valid SVG, every coordinate finite and inside the view box."""
    mesh = _nut()
    tm = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
    cam = data.draw(cameras(tm))
    opts = data.draw(curve_options)
    with time_limit(120):
        try:
            drawing = _nut_renderer().render(cam, contours="smooth", **opts)
        except LineartError as exc:
            event(f"refused: {type(exc).__name__}")
            return
        _drawn_in_view(drawing, cam)


_NUT: list = []


def _nut_renderer() -> lineart.Renderer:
    if not _NUT:
        _NUT.append(lineart.Renderer(Path(__file__).parent / "data" / "nut.ply"))
    return _NUT[0]


def _nut() -> lineart.Mesh:
    return _nut_renderer().mesh


# ====================================================================== what the fuzzer found
# Pipeline bugs in lineart/visibility.py (not this files to change), each reduced to a
# small constructed case. ``strict``: the test fails loudly once the bug is fixed, so the marker
# gets removed and the case becomes a plain regression test.


def test_telephoto_view_of_an_intersection_line_does_not_crash():
    """Two interpenetrating boxes, zoomed on the middle of their intersection line: nothing but
    that line is in view."""
    a = trimesh.creation.box(extents=[2, 2, 2])
    b = trimesh.creation.box(extents=[1, 1, 1.5])
    b.apply_translation([0, 0, 1.25])
    cam = Camera(
        eye=(3.5, -0.9, 3.4),
        target=(0.5, 0.0, 1.0),
        up=(0, 0, 1),
        fov_deg=5.0,
        ortho_height=None,
        width=100,
        height=100,
    )
    d = lineart.render(trimesh.util.concatenate([a, b]), cam)
    assert len(d.paths("intersection")) == 1


def _pieces_of(renderer: lineart.Renderer, drawing, a: int, b: int) -> list[tuple[float, float, int]]:
    """``(lam0, lam1, qi)`` of the pieces of the mesh edge between vertices ``a`` and ``b``,
    ``lam`` measured from ``a``."""
    e = int(np.flatnonzero((np.sort(renderer.mesh.edges, axis=1) == sorted((a, b))).all(axis=1))[0])
    flip = renderer.mesh.edges[e, 0] != a
    st_ = drawing.pieces
    out = []
    for i in np.flatnonzero(st_.edge == e):
        l0, l1 = sorted((1 - st_.lam[i]) if flip else st_.lam[i])
        out.append((float(l0), float(l1), int(st_.qi[i])))
    return sorted(out)


def test_ortho_camera_inside_a_mesh_splits_at_the_near_plane():
    """A triangle reaching from behind an orthographic eye to in front of it hides part of a
    vertical line behind it: exactly between the triangle's front border (z = 0.5) and its
    near-plane cut (z = -0.25)."""
    v = np.array([[-1, 1, 0.5], [1, 1, 0.5], [0, -1, -1], [0, 3, -1.5], [0, 3, 1.5], [1, 3, 0]], float)
    r = lineart.Renderer(trimesh.Trimesh(v, [[0, 1, 2], [3, 5, 4]], process=False))
    cam = Camera(eye=(0, 0, 0), target=(0, 1, 0), up=(0, 0, 1), fov_deg=None, ortho_height=4, width=200, height=200)
    d = r.render(cam, hidden=True)
    pieces = _pieces_of(r, d, 3, 4)  # lam 0 at z = -1.5, 1 at z = 1.5; one px is lam 1/150
    lam_cut, lam_border = (-0.25 + 1.5) / 3, (0.5 + 1.5) / 3
    assert [p[2] for p in pieces] == [0, 1, 0]
    assert pieces[0][1] == pytest.approx(lam_cut, abs=0.1 / 150)
    assert pieces[1][1] == pytest.approx(lam_border, abs=0.1 / 150)


def test_line_diving_behind_a_face_at_its_end_vertex_is_hidden_where_deeper_than_the_allowance():
    """A face-on triangle F and a border line L leaving F's corner and sinking behind F by 0.2
    world units per unit (one footprint is 0.1); a third triangle pierced by L splits it at x = 1.8.
    L may be drawn where it is at most 2.5 footprints behind F (x <= 1.25), not beyond. (Once a
    known limit: the grazing allowance was decided at one point per piece, and L was drawn up to
    its next split, 3.6 footprints deep.)"""
    v = np.array(
        [
            [0, 0, 0],
            [4, 1, 0],
            [4, -1, 0],
            [4, 0, -0.8],
            [4, 0.3, -0.8],
            [1.8, -0.5, -1],
            [1.8, 0.5, -1],
            [1.8, 0, -0.1],
        ],
        float,
    )
    r = lineart.Renderer(trimesh.Trimesh(v, [[0, 2, 1], [0, 3, 4], [5, 6, 7]], process=False))
    cam = Camera(eye=(2, 0, 10), target=(2, 0, 0), up=(0, 1, 0), fov_deg=None, ortho_height=10, width=100, height=100)
    assert cam.footprint(10.0) == pytest.approx(0.1)
    d = r.render(cam, perceptual=False)
    visible = [p for p in _pieces_of(r, d, 0, 3) if p[2] == 0]
    assert all(p[1] <= (1.25 + 0.01) / 4 for p in visible), visible


def test_telephoto_crease_hidden_by_faces_around_its_end_vertex_is_hidden():
    """Found by the fuzzer: a 16 px telephoto view of the nut, where one pixel footprint is 2% of
    the model. A crease lies behind a face around its end vertex (within the 2-footprint grazing
    allowance at its midpoint) and, near its other end, behind a face sharing no vertex with it
    by 3.3 footprints: it was drawn whole, it must be hidden there."""
    cam = Camera(
        eye=(127.01909574385022, -315.05850244752577, 76.0238236921196),
        target=(81.36111831665039, -81.90737915039062, -81.36111831665039),
        up=(1.3040000451301372, 0.9470809631292422, -0.7037352358069926),
        fov_deg=5.0,
        ortho_height=None,
        width=16,
        height=16,
    )
    drawing = _nut_renderer().render(cam, crease_deg=0.0, hidden=True, perceptual=False)
    checked, _ = _check_visible_by_rays(drawing, _nut(), cam, record=False)
    assert checked > 100
