"""Check an SVG drawing against a real render of the same mesh through the same camera.

Optional extra: ``pip install 'lineart[preview]'`` (pyvista, resvg-py, pillow).

1. :func:`render_buffers`: pyvista renders the mesh through the camera (``docs/camera.md``, pixel
   for pixel, see :func:`lineart.preview.apply_camera`): the face seen at every pixel centre,
   and a grey flat-shaded picture. From the face ids come the normal buffer (the face normal,
   turned towards the viewer) and the depth buffer (the hit face's plane along each pixel's
   ray: the z-buffer's value without its 24-bit quantization) and the material buffer.
2. :func:`render_edges`: the image-space edge detector of the classic toon post-process, a
   Sobel filter over those buffers, thresholded:

   * depth: the Sobel response of the depth (of ``1/depth`` for a perspective camera, which is
     affine in the image on a plane) minus the response the pixel's own plane predicts, in
     pixel footprints (world size of a pixel at that depth); a line where it exceeds
     ``jump_px`` (6, as the per-pixel reference's continuity tolerance);
   * normals: the Sobel filter over the normal buffer gives each pixel's edge direction (as in
     Canny's detector); a crease where the normals one pixel to either side along it differ by
     at least ``crease_deg`` (a threshold on the Sobel magnitude itself would depend on the
     edge's orientation by 12%);
   * the outline (a mesh pixel next to background) and material changes between neighbours.
3. :func:`compare`: the SVG's visible line layers are rasterized at the camera's size, 1 px wide
   (:func:`lineart.raster.layer_mask`), and scored with Euclidean distance transforms:
   ``line_precision`` = share of drawn pixels within ``tolerance_px`` of a render edge,
   ``line_recall`` = share of render-edge pixels within ``tolerance_px`` of a drawn pixel. With a
   ``tones`` layer, ``tone_agreement`` = share of mesh pixels (more than 2 px from a tone
   boundary or the outline) whose SVG tone equals the render's tone from the same light and
   thresholds.

The camera and crease angle embedded in the SVG's metadata are the defaults.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy import ndimage

from lineart.core.camera import Camera
from lineart.core.errors import OptionError, OutputError
from lineart.options import DEFAULTS
from lineart.output.raster import LINE_LAYERS, layer_labels, layer_mask, render_in_frame, write_image

if TYPE_CHECKING:  # pragma: no cover
    from lineart.mesh.model import Mesh

#: Default distance, pixels, within which a drawn pixel and a render edge pixel match.
DEFAULT_TOLERANCE_PX = 2.0
#: Depth jump, in pixel footprints at one pixel, that the render shows as a line.
DEFAULT_JUMP_PX = 6.0
#: Tone comparison ignores pixels within this many pixels of a tone boundary or the outline.
TONE_MARGIN_PX = 2.0

#: Overlay colours (RGB): SVG line matched by a render edge, SVG line with none near (false
#: line), render edge with no SVG line near (missed).
COLOR_LINE = (220, 0, 0)
COLOR_FALSE = (255, 150, 0)
COLOR_MISSED = (0, 90, 255)


@dataclass(frozen=True)
class RenderBuffers:
    """Per-pixel buffers of a pyvista render (rows from the top, ``docs/camera.md`` pixels).

    * ``face`` (H, W) int64 face id (-1: background);
    * ``depth`` (H, W) float64 camera depth ``z`` (world units, NaN on background);
    * ``normal`` (H, W, 3) float64 unit face normal turned towards the viewer (0 on background);
    * ``material`` (H, W) int64 material id (-1 on background);
    * ``shaded`` (H, W, 3) uint8 grey flat-shaded render on white, or None.
    """

    camera: Camera
    face: np.ndarray
    depth: np.ndarray
    normal: np.ndarray
    material: np.ndarray
    shaded: np.ndarray | None = None

    @property
    def hit(self) -> np.ndarray:
        """(H, W) bool: pixels that see the mesh."""
        return self.face >= 0


def buffers_from_faces(mesh: Mesh, camera: Camera, face: np.ndarray, shaded: np.ndarray | None = None) -> RenderBuffers:
    """Depth, normal and material buffers from a face-id image ``face`` (H, W) int64."""
    h, w = face.shape
    hit = face >= 0
    jj, ii = np.nonzero(hit)
    f = face[hit]
    o, d = camera.pixel_rays(np.stack([ii + 0.5, jj + 0.5], axis=1))
    n = np.asarray(mesh.face_normals)[f]
    q = np.asarray(mesh.vertices)[np.asarray(mesh.faces)[f, 0]]
    nd = np.einsum("ij,ij->i", n, d)
    safe = np.where(np.abs(nd) > 1e-12, nd, 1e-12)
    t = np.einsum("ij,ij->i", n, q - o) / safe
    z = (o + t[:, None] * d - camera.eye) @ camera.forward
    # near edge-on faces the plane intersection is ill-conditioned: the hit lies on the triangle
    zv = (np.asarray(mesh.vertices)[np.asarray(mesh.faces)[f]] - camera.eye) @ camera.forward  # (N, 3)
    z = np.clip(np.nan_to_num(z, nan=0.0), zv.min(axis=1), zv.max(axis=1))
    depth = np.full((h, w), np.nan)
    depth[hit] = z
    normal = np.zeros((h, w, 3))
    normal[hit] = np.where((nd > 0)[:, None], -n, n)  # two-sided: towards the viewer
    material = np.full((h, w), -1, dtype=np.int64)
    material[hit] = np.asarray(mesh.face_material)[f]
    return RenderBuffers(camera, face, depth, normal, material, shaded)


def render_buffers(mesh: Mesh, camera: Camera, *, shaded: bool = True) -> RenderBuffers:
    """Render ``mesh`` with pyvista through ``camera`` and return its :class:`RenderBuffers`."""
    from lineart.inspect.preview import new_plotter, render_face_ids, render_shaded

    plotter = new_plotter(camera.width, camera.height)
    try:
        face = render_face_ids(mesh, camera, plotter)
        img = render_shaded(mesh, camera, plotter) if shaded else None
    finally:
        plotter.close()
    return buffers_from_faces(mesh, camera, face, img)


def _plane_gradient(mesh: Mesh, b: RenderBuffers) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(value, d/dx, d/dy) of the depth channel per hit pixel: ``1/z`` (perspective) or ``z``
    (orthographic), with its exact image gradient on the pixel's face plane (per pixel)."""
    cam = b.camera
    hit = b.hit
    f = b.face[hit]
    n = np.asarray(mesh.face_normals)[f]
    s = cam.scale
    nr = n @ cam.right
    nu = n @ cam.true_up
    z = b.depth[hit]
    if cam.perspective:
        q = np.asarray(mesh.vertices)[np.asarray(mesh.faces)[f, 0]]
        c = np.einsum("ij,ij->i", n, q - cam.eye)
        c = np.where(np.abs(c) > 1e-300, c, 1e-300)
        return 1.0 / z, nr / (s * c), -nu / (s * c)
    nf = n @ cam.forward
    nf = np.where(np.abs(nf) > 1e-12, nf, 1e-12)
    return z, -nr / (s * nf), nu / (s * nf)


def render_edges(
    mesh: Mesh, buffers: RenderBuffers, *, crease_deg: float = DEFAULTS.crease_deg, jump_px: float = DEFAULT_JUMP_PX
) -> np.ndarray:
    """(H, W) bool: the render's own edges (see the module docstring). ``crease_deg``: degrees
    between normals; ``jump_px``: depth jump in pixel footprints."""
    cam = buffers.camera
    hit = buffers.hit
    # the image border is not an outline: pad with copies of the edge pixels
    hp = np.pad(hit, 1, mode="edge")
    outline = hit & ~(hp[:-2, 1:-1] & hp[2:, 1:-1] & hp[1:-1, :-2] & hp[1:-1, 2:])
    interior = ndimage.binary_erosion(hit, np.ones((3, 3), bool), border_value=1)

    # depth: Sobel of the depth channel minus the pixel's own plane response, in footprints
    val, gx, gy = _plane_gradient(mesh, buffers)
    chan = np.zeros(hit.shape)
    chan[hit] = val
    sx = ndimage.sobel(chan, axis=1, mode="nearest")[hit] - 8.0 * gx
    sy = ndimage.sobel(chan, axis=0, mode="nearest")[hit] - 8.0 * gy
    resid = np.hypot(sx, sy) / 4.0  # a step of size J responds 4 J
    foot = cam.scale * (buffers.depth[hit] if cam.perspective else 1.0)
    raw = np.zeros(hit.shape, bool)
    raw[hit] = resid * foot > jump_px
    # a jump shows from both sides: keep pixels with a jumping 8-neighbour on another face (so a
    # crease between planes of different slope is a jump only when neither plane continues the
    # other, as in the per-pixel reference's continuity test, either way)
    jump = raw & _neighbour_on_other_face(buffers.face, raw)

    # normals: the Sobel filter gives the edge direction (principal direction of the normal
    # buffer's image gradient, to the nearest 45 degrees); a crease where the normal one pixel to
    # either side along it differs by at least the crease angle (isotropic, unlike a threshold
    # on the Sobel magnitude, whose response to a step varies by 12% with its orientation)
    crease = _normal_edges(buffers.normal, hit, crease_deg)

    return outline | (interior & (jump | crease)) | _material_edges(mesh, buffers)


def _neighbour_on_other_face(face: np.ndarray, flag: np.ndarray) -> np.ndarray:
    """(H, W) bool: some 8-neighbour has ``flag`` set and sees another face than the pixel."""
    h, w = face.shape
    fp = np.pad(face, 1, mode="constant", constant_values=-1)
    gp = np.pad(flag, 1, mode="constant", constant_values=False)
    out = np.zeros(face.shape, bool)
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            if dr or dc:
                out |= gp[1 + dr : 1 + dr + h, 1 + dc : 1 + dc + w] & (
                    fp[1 + dr : 1 + dr + h, 1 + dc : 1 + dc + w] != face
                )
    return out


#: Two faces whose normals are within this angle (degrees) and share no vertex are overlapping
#: copies (they z-fight): a material change between them is no line (as in ``docs/camera.md``).
COPLANAR_DEG = 0.8


def _material_edges(mesh: Mesh, b: RenderBuffers) -> np.ndarray:
    """(H, W) bool: pixels whose 4-neighbour sees a face of another material, except between
    coplanar faces that share no vertex (overlapping copies)."""
    face, mat, hit = b.face, b.material, b.hit
    faces = np.asarray(mesh.faces)
    normals = np.asarray(mesh.face_normals)
    cos_coplanar = math.cos(math.radians(COPLANAR_DEG))
    h, w = face.shape
    fp = np.pad(face, 1, mode="edge")
    out = np.zeros(hit.shape, bool)
    for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1)):
        nb = fp[1 + dr : 1 + dr + h, 1 + dc : 1 + dc + w]
        cand = hit & (nb >= 0)
        cand[cand] = np.asarray(mesh.face_material)[nb[cand]] != mat[cand]
        if not cand.any():
            continue
        fa, fb = face[cand], nb[cand]
        shared = (faces[fa][:, :, None] == faces[fb][:, None, :]).any(axis=(1, 2))
        coplanar = np.abs(np.einsum("ij,ij->i", normals[fa], normals[fb])) >= cos_coplanar
        cand[cand] = shared | ~coplanar
        out |= cand
    return out


_STEPS = ((0, 1), (1, 1), (1, 0), (1, -1))  # (drow, dcol) for gradient angles 0, 45, 90, 135 degrees


def _normal_edges(normal: np.ndarray, hit: np.ndarray, crease_deg: float) -> np.ndarray:
    """(H, W) bool: pixels whose normal differs by >= ``crease_deg`` from the normal one pixel
    away along the Sobel gradient direction of the normal buffer (``normal`` (H, W, 3))."""
    gx = np.stack([ndimage.sobel(normal[..., k], axis=1, mode="nearest") for k in range(3)], axis=-1)
    gy = np.stack([ndimage.sobel(normal[..., k], axis=0, mode="nearest") for k in range(3)], axis=-1)
    a = np.einsum("ijk,ijk->ij", gx, gx)
    c = np.einsum("ijk,ijk->ij", gy, gy)
    r, q = np.nonzero(hit & ((a + c) > 1e-12))  # only pixels where the normal changes
    a, c = a[r, q], c[r, q]
    b = np.einsum("ij,ij->i", gx[r, q], gy[r, q])
    theta = 0.5 * np.arctan2(2.0 * b, a - c)  # principal gradient direction, x right, y down
    k = np.round(theta / (np.pi / 4)).astype(np.int64) % 4
    steps = np.asarray(_STEPS)[k]
    h, w = hit.shape
    cos_crease = math.cos(math.radians(crease_deg)) + 1e-9
    n0 = normal[r, q]
    found = np.zeros(len(r), bool)
    for sgn in (1, -1):
        rr, qq = r + sgn * steps[:, 0], q + sgn * steps[:, 1]
        inside = (rr >= 0) & (rr < h) & (qq >= 0) & (qq < w)
        rr, qq = np.clip(rr, 0, h - 1), np.clip(qq, 0, w - 1)
        found |= inside & hit[rr, qq] & (np.einsum("ij,ij->i", n0, normal[rr, qq]) <= cos_crease)
    out = np.zeros(hit.shape, bool)
    out[r[found], q[found]] = True
    return out


def _distance_to(mask: np.ndarray) -> np.ndarray:
    if not mask.any():
        return np.full(mask.shape, np.inf)
    return ndimage.distance_transform_edt(~mask)


def line_scores(drawn: np.ndarray, reference: np.ndarray, tolerance_px: float) -> dict[str, float]:
    """Precision, recall and F1 of ``drawn`` against ``reference`` (both (H, W) bool) at
    ``tolerance_px``. Nothing drawn: precision 1; nothing to find: recall 1."""
    drawn, reference = np.asarray(drawn, bool), np.asarray(reference, bool)
    if drawn.shape != reference.shape:
        raise OptionError(f"image sizes differ: {drawn.shape} and {reference.shape}")
    return _scores(drawn, reference, _distance_to(reference), _distance_to(drawn), tolerance_px)


def _scores(
    drawn: np.ndarray, reference: np.ndarray, to_ref: np.ndarray, to_drawn: np.ndarray, tolerance_px: float
) -> dict[str, float]:
    p = float((to_ref[drawn] <= tolerance_px).mean()) if drawn.any() else 1.0
    r = float((to_drawn[reference] <= tolerance_px).mean()) if reference.any() else 1.0
    f1 = 2 * p * r / (p + r) if p + r > 0 else 0.0
    return {"line_precision": p, "line_recall": r, "line_f1": f1}


# ------------------------------------------------------------------------------------ tones


def tone_settings(settings: dict[str, Any]) -> dict[str, Any] | None:
    """The tone settings a drawing embeds (``settings["tones"]`` of :mod:`lineart.tones`: ``names``
    dark to light, ``thresholds``, ``light_world``, ``smooth``), or None without tones."""
    t = settings.get("tones")
    if not isinstance(t, dict) or t.get("fill") is False:
        return None
    names, thr, light = t.get("names"), t.get("thresholds"), t.get("light_world")
    if not names or thr is None or light is None or len(thr) != len(names) - 1:
        return None
    return t


def render_tones(
    mesh: Mesh, buffers: RenderBuffers, light: np.ndarray, thresholds: list[float], *, smooth: bool = False
) -> np.ndarray:
    """(H, W) int64 tone per pixel (-1 on background): ``i = clip(n . L, 0, 1)`` with the
    two-sided normal (flat), or ``n . L`` interpolated across the face from the vertex normals
    at the pixel's hit point (``smooth``); tone = number of ``thresholds`` at or below ``i``.
    ``light``: (3,) world direction towards the light."""
    L = np.asarray(light, dtype=np.float64).reshape(3)
    L = L / np.linalg.norm(L)
    hit = buffers.hit
    if smooth:
        cam = buffers.camera
        jj, ii = np.nonzero(hit)
        f = buffers.face[hit]
        o, d = cam.pixel_rays(np.stack([ii + 0.5, jj + 0.5], axis=1))
        z = buffers.depth[hit]
        p = o + d * (z / (d @ cam.forward))[:, None] if cam.perspective else o + d * z[:, None]
        tri = np.asarray(mesh.vertices)[np.asarray(mesh.faces)[f]]  # (N, 3, 3)
        bary = _barycentric(p, tri)
        vdot = np.asarray(mesh.vertex_normals)[np.asarray(mesh.faces)[f]] @ L  # (N, 3)
        flip = np.einsum("ij,ij->i", np.asarray(mesh.face_normals)[f], buffers.normal[hit]) < 0
        val = np.einsum("ij,ij->i", bary, vdot)
        i = np.zeros(hit.shape)
        i[hit] = np.clip(np.where(flip, -val, val), 0.0, 1.0)
    else:
        i = np.clip(buffers.normal @ L, 0.0, 1.0)
    tone = np.searchsorted(np.asarray(thresholds, dtype=np.float64), i, side="right")
    return np.where(hit, tone, -1)


def _barycentric(p: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """(N, 3) barycentric coordinates of points ``p`` (N, 3) in triangles ``tri`` (N, 3, 3)."""
    e0, e1, v = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0], p - tri[:, 0]
    d00, d01, d11 = (e0 * e0).sum(1), (e0 * e1).sum(1), (e1 * e1).sum(1)
    d20, d21 = (v * e0).sum(1), (v * e1).sum(1)
    den = np.where(np.abs(d00 * d11 - d01 * d01) > 0, d00 * d11 - d01 * d01, 1.0)
    b1 = (d11 * d20 - d01 * d21) / den
    b2 = (d00 * d21 - d01 * d20) / den
    return np.stack([1.0 - b1 - b2, b1, b2], axis=1)


def tone_agreement(
    mesh: Mesh, svg_text: str, buffers: RenderBuffers, settings: dict[str, Any], metadata: dict[str, Any] | None = None
) -> tuple[float | None, int]:
    """(share of agreeing pixels or None, pixels compared): each tone sub-layer of the SVG's
    ``tones`` layer rasterized filled, against :func:`render_tones` with the drawing's light and
    thresholds, counting mesh pixels more than :data:`TONE_MARGIN_PX` from a tone boundary or
    the outline (``docs/camera.md``). None when the SVG has no tones."""
    ts = tone_settings(settings)
    if ts is None:
        return None, 0
    names = [str(n) for n in ts["names"]]
    present = {lab for lab, parent in layer_labels(svg_text) if parent == "tones"}
    if not present:
        return None, 0
    cam = buffers.camera
    svg_tone = np.full((cam.height, cam.width), -1, dtype=np.int64)
    count = np.zeros((cam.height, cam.width), dtype=np.int64)
    for k, name in enumerate(names):
        if name in present:
            mask = layer_mask(svg_text, cam.width, cam.height, [name], fill=True, metadata=metadata)
            svg_tone[mask] = k
            count += mask
    svg_tone[count > 1] = -2  # overlapping regions agree with nothing
    ref = render_tones(
        mesh,
        buffers,
        np.asarray(ts["light_world"], dtype=np.float64),
        [float(t) for t in ts["thresholds"]],
        smooth=bool(ts.get("smooth")),
    )
    rp = np.pad(ref, 1, mode="edge")
    boundary = np.zeros(ref.shape, bool)
    for nb in (rp[:-2, 1:-1], rp[2:, 1:-1], rp[1:-1, :-2], rp[1:-1, 2:]):
        boundary |= nb != ref
    counted = buffers.hit & (_distance_to(boundary) > TONE_MARGIN_PX)
    n = int(counted.sum())
    if n == 0:
        return None, 0
    return float((svg_tone[counted] == ref[counted]).mean()), n


# ------------------------------------------------------------------------------- comparison


@dataclass
class Comparison:
    """The result of :func:`compare`: figures (:meth:`report`) and pictures (:meth:`overlay`,
    :meth:`side_by_side`); ``drawn`` and ``edges`` are (H, W) bool images."""

    buffers: RenderBuffers
    drawn: np.ndarray
    edges: np.ndarray
    tolerance_px: float
    scores: dict[str, float]
    tone_agreement: float | None
    tone_pixels: int
    svg_picture: np.ndarray
    info: dict[str, Any] = field(default_factory=dict)
    _dist: tuple[np.ndarray, np.ndarray] | None = field(default=None, repr=False)

    @property
    def line_precision(self) -> float:
        return self.scores["line_precision"]

    @property
    def line_recall(self) -> float:
        return self.scores["line_recall"]

    def _matches(self) -> tuple[np.ndarray, np.ndarray]:
        """(false_line, missed): drawn pixels with no render edge near, render edges with no
        drawn pixel near (both (H, W) bool)."""
        if self._dist is None:
            self._dist = (_distance_to(self.edges), _distance_to(self.drawn))
        to_edges, to_drawn = self._dist
        return self.drawn & (to_edges > self.tolerance_px), self.edges & (to_drawn > self.tolerance_px)

    def report(self) -> dict[str, Any]:
        """The figures as a JSON-ready dict (keys ``line_precision``, ``line_recall``,
        ``line_f1``, ``tolerance_px``, ``tone_agreement`` (None without tones), counts, ...)."""
        false_line, missed = self._matches()
        out: dict[str, Any] = {
            **{k: round(v, 6) for k, v in self.scores.items()},
            "tolerance_px": float(self.tolerance_px),
            "tone_agreement": None if self.tone_agreement is None else round(self.tone_agreement, 6),
            "tone_pixels": int(self.tone_pixels),
            "drawn_pixels": int(self.drawn.sum()),
            "edge_pixels": int(self.edges.sum()),
            "false_line_pixels": int(false_line.sum()),
            "missed_edge_pixels": int(missed.sum()),
            "mesh_pixels": int(self.buffers.hit.sum()),
            "camera": self.buffers.camera.to_dict(),
            "legend": {
                "red": "SVG line matched by a render edge",
                "orange": "SVG line with no render edge near",
                "blue": "render edge with no SVG line near",
                "grey": "pyvista render",
            },
        }
        out.update(self.info)
        return out

    def overlay(self) -> np.ndarray:
        """(H, W, 3) uint8: the render in grey, SVG lines in red on top (orange where no
        render edge is near), render edges with no SVG line near in blue."""
        false_line, missed = self._matches()
        base = self.buffers.shaded
        if base is None:
            base = np.where(self.buffers.hit[..., None], 200, 255).astype(np.uint8) * np.ones(3, np.uint8)
        grey = base.astype(np.float64) @ np.array([0.299, 0.587, 0.114])
        img = np.repeat((255 - 0.5 * (255 - grey))[..., None], 3, axis=2).astype(np.uint8)  # lighter grey
        img[missed] = COLOR_MISSED
        img[self.drawn] = COLOR_LINE
        img[false_line] = COLOR_FALSE
        return img

    def side_by_side(self) -> np.ndarray:
        """(H, 2W + 8, 3) uint8: left the render with its detected edges in black, right the SVG
        as drawn (its own styles) on white."""
        base = self.buffers.shaded
        if base is None:
            base = np.where(self.buffers.hit[..., None], 200, 255).astype(np.uint8) * np.ones(3, np.uint8)
        left = base.copy()
        left[self.edges] = (0, 0, 0)
        gap = np.full((left.shape[0], 8, 3), 255, np.uint8)
        return np.concatenate([left, gap, self.svg_picture[..., :3]], axis=1)

    def save(self, path: str | Path) -> dict[str, Path]:
        """Write the overlay to ``path`` (a ``.png``), the side-by-side image to
        ``<stem>-side.png`` and the report to ``<stem>.json`` (all atomic). Returns the paths."""
        from lineart.core.atomic import atomic_write_text

        path = Path(path)
        if path.suffix.lower() != ".png":
            raise OutputError(f"the comparison report must be a .png path, got {str(path)!r}")
        paths = {
            "overlay": path,
            "side_by_side": path.with_name(path.stem + "-side.png"),
            "report": path.with_suffix(".json"),
        }
        write_image(paths["overlay"], self.overlay())
        write_image(paths["side_by_side"], self.side_by_side())
        atomic_write_text(paths["report"], json.dumps(self.report(), indent=2, sort_keys=True) + "\n")
        return paths


def _svg_text(svg: str | Path) -> tuple[str, str | None]:
    if isinstance(svg, str) and svg.lstrip().startswith("<"):
        return svg, None
    p = Path(svg)
    try:
        return p.read_text(encoding="utf-8"), str(p)
    except (OSError, UnicodeDecodeError) as exc:
        raise OptionError(f"cannot read SVG {p}: {getattr(exc, 'strerror', None) or exc}") from None


def compare(
    source: Any,
    svg: str | Path,
    camera: Camera | dict | str | None = None,
    *,
    crease_deg: float | None = None,
    tolerance_px: float = DEFAULT_TOLERANCE_PX,
    jump_px: float = DEFAULT_JUMP_PX,
    layers: tuple[str, ...] = LINE_LAYERS,
    up_axis: str | None = None,
) -> Comparison:
    """Compare an SVG drawing with a pyvista render of ``source`` through the same camera.

    ``source``: a path, trimesh object, :class:`~lineart.mesh.Mesh` or :class:`lineart.Renderer`.
    ``svg``: SVG text or a path. ``camera`` and ``crease_deg`` (degrees) default to those in the
    SVG's lineart metadata. ``tolerance_px``: match distance, pixels. Returns a
    :class:`Comparison`.
    """
    from lineart.mesh.model import Mesh
    from lineart.output.svg import read_metadata
    from lineart.recipe import Renderer
    from lineart.renderer import make_camera

    if not (tolerance_px >= 0 and math.isfinite(tolerance_px)):
        raise OptionError(f"tolerance must be 0 or more pixels, got {tolerance_px}")
    text, svg_path = _svg_text(svg)
    meta = read_metadata(text)
    settings: dict[str, Any] = dict((meta or {}).get("settings") or {})
    if isinstance(source, Renderer):
        mesh = source.mesh
    elif isinstance(source, Mesh):
        mesh = source
    else:
        mesh = Renderer(source, up_axis=up_axis).mesh
    if camera is None:
        if not meta or "camera" not in meta:
            raise OptionError("the SVG has no lineart camera in its metadata: give a camera")
        cam = Camera.from_dict(meta["camera"])
    else:
        cam = make_camera(mesh, camera)
    crease = float(settings.get("crease_deg", DEFAULTS.crease_deg)) if crease_deg is None else float(crease_deg)
    if not (0.0 <= crease <= 180.0):
        raise OptionError(f"crease angle must be between 0 and 180 degrees, got {crease}")

    buffers = render_buffers(mesh, cam)
    edges = render_edges(mesh, buffers, crease_deg=crease, jump_px=jump_px)
    present = {lab for lab, _ in layer_labels(text)}
    compared = [lab for lab in layers if lab in present]
    drawn = layer_mask(text, cam.width, cam.height, compared, metadata=meta)
    to_edges, to_drawn = _distance_to(edges), _distance_to(drawn)
    scores = _scores(drawn, edges, to_edges, to_drawn, tolerance_px)
    tone, tone_n = tone_agreement(mesh, text, buffers, settings, meta)
    info = {
        "mesh": getattr(mesh, "name", None),
        "svg": svg_path,
        "crease_deg": crease,
        "jump_px": float(jump_px),
        "layers_compared": compared,
        "camera_from": "svg metadata" if camera is None else "given",
    }
    return Comparison(
        buffers,
        drawn,
        edges,
        float(tolerance_px),
        scores,
        tone,
        tone_n,
        render_in_frame(text, cam.width, cam.height, metadata=meta),
        info,
        (to_edges, to_drawn),
    )


__all__ = [
    "compare",
    "Comparison",
    "RenderBuffers",
    "render_buffers",
    "buffers_from_faces",
    "render_edges",
    "line_scores",
    "tone_agreement",
    "render_tones",
    "tone_settings",
    "DEFAULT_TOLERANCE_PX",
]
