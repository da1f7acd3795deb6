"""A pyvista view of a mesh with its classified edges, through lineart's own camera.

Optional extra: ``pip install 'lineart[preview]'`` (pyvista, resvg-py, pillow).

* :func:`preview` returns a ``pyvista.Plotter`` showing the mesh flat-shaded and the drawing's
  pieces as coloured 3D lines per layer (:data:`LAYER_COLORS`; hidden pieces faint grey, drawn
  over the surface), seen through the drawing's camera. ``.show()`` opens a window, or shows it
  inline with pyvista's notebook backend; :func:`screenshot` renders off-screen to a PNG.
* :func:`apply_camera` sets a VTK camera from a :class:`~lineart.camera.Camera` so that a
  render matches lineart's drawing pixel for pixel (``docs/camera.md``): ``position = eye``,
  ``focal_point = target``, ``view_up = up``, ``view_angle = fov_deg`` (VTK's view angle is
  vertical, whatever the aspect), ``parallel_scale = ortho_height / 2``, principal point at the
  image centre, and an explicit clipping range around the mesh (VTK's automatic one is turned
  off). ``screenshot()`` rows start at the top of the image, like lineart's pixel rows.
* :func:`render_face_ids` renders the index of the face seen at every pixel centre (flat
  24-bit colour codes, no lighting, no anti-aliasing), the basis of :mod:`lineart.compare`.

Headless machines (no display, no GPU): Mesa's software OpenGL through EGL (Debian
``libegl1 libegl-mesa0 libgl1-mesa-dri``); when no display is set on Linux, lineart sets
``VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow`` before VTK makes its first window (a value the
user set is kept; ``vtkOSOpenGLRenderWindow`` with ``libosmesa6`` is the fallback).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from lineart.core.camera import Camera, bounding_sphere
from lineart.core.errors import LineartError, OptionError
from lineart.options import DEFAULTS

if TYPE_CHECKING:  # pragma: no cover
    from lineart.drawing import Drawing
    from lineart.fills.options import ToneOptions
    from lineart.mesh.model import Mesh

#: Colour (RGB 0..1) of each line layer in the preview.
LAYER_COLORS: dict[str, tuple[float, float, float]] = {
    "silhouette": (0.84, 0.15, 0.16),
    "border": (0.12, 0.47, 0.71),
    "crease": (0.17, 0.63, 0.17),
    "material": (0.58, 0.40, 0.74),
    "intersection": (1.00, 0.50, 0.05),
    "hidden": (0.55, 0.55, 0.55),
}
#: Surface colour of the mesh (linear grey) in the preview and the comparison render.
SURFACE_GREY = 0.82
#: The near plane of ``docs/camera.md``: this fraction of the scene's bounding-sphere diameter.
NEAR_FRACTION = 1e-4
#: Smooth tones in the preview: lookup-table steps per unit of ``n . L`` (tone boundaries are
#: placed to within 1/this of the drawing's; the table is a 1D texture, kept under 16384).
SMOOTH_TONE_STEPS = 512
#: Face ids are coded in 24-bit colour: this many faces per rendering pass.
_IDS_PER_PASS = (1 << 24) - 1


class PreviewError(LineartError):
    """pyvista/VTK is not installed, or no OpenGL context can be made (headless set-up)."""


def _headless() -> bool:
    return sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def has_display() -> bool:
    """Whether a window can be opened (not a headless Linux machine)."""
    return not _headless()


def pyvista_module() -> Any:
    """Import pyvista, choosing VTK's EGL window first on a headless Linux machine (unless the
    user set ``VTK_DEFAULT_OPENGL_WINDOW``). Raises :class:`PreviewError` if it is missing."""
    if _headless() and "VTK_DEFAULT_OPENGL_WINDOW" not in os.environ:
        os.environ["VTK_DEFAULT_OPENGL_WINDOW"] = "vtkEGLRenderWindow"
    try:
        import pyvista
    except ImportError as exc:
        raise PreviewError(
            f"the preview needs pyvista, which cannot be imported ({exc}): pip install 'lineart[preview]'"
        ) from None
    return pyvista


def new_plotter(
    width: int, height: int, *, off_screen: bool = True, notebook: bool | None = None, lighting: str | None = "none"
) -> Any:
    """A ``pyvista.Plotter`` of exactly ``width`` x ``height`` pixels, no anti-aliasing.

    ``lighting="none"`` leaves the scene unlit (add lights yourself); ``None`` is pyvista's
    default. Raises :class:`PreviewError` if no OpenGL context can be created.
    """
    pv = pyvista_module()
    try:
        p = pv.Plotter(
            off_screen=off_screen,
            notebook=notebook,
            window_size=(int(width), int(height)),
            lighting=lighting,
            image_scale=1,
        )
        p.disable_anti_aliasing()
        p.render_window.SetMultiSamples(0)
        p.set_background((1.0, 1.0, 1.0))
    except Exception as exc:  # noqa: BLE001 - VTK raises anything when GL is missing
        raise PreviewError(
            f"cannot create a VTK render window ({exc}); on a headless Linux machine "
            "install Debian libegl1 libegl-mesa0 libgl1-mesa-dri (or libosmesa6 with "
            "VTK_DEFAULT_OPENGL_WINDOW=vtkOSOpenGLRenderWindow)"
        ) from None
    if not p.render_window.SupportsOpenGL():
        p.close()
        raise PreviewError(
            "VTK found no working OpenGL: on a headless Linux machine install Debian "
            "libegl1 libegl-mesa0 libgl1-mesa-dri (or libosmesa6 with "
            "VTK_DEFAULT_OPENGL_WINDOW=vtkOSOpenGLRenderWindow)"
        )
    return p


def clipping_range(camera: Camera, vertices: np.ndarray) -> tuple[float, float]:
    """(near, far) depths, world units, that keep every vertex of ``vertices`` (N, 3) in view:
    near is never closer than ``docs/camera.md``'s near plane (1e-4 of the bounding-sphere diameter)."""
    v = np.asarray(vertices, dtype=np.float64)
    _, radius = bounding_sphere(v)
    diameter = 2.0 * radius if radius > 0 else 1.0
    z = (v - camera.eye) @ camera.forward
    pad = 1e-3 * diameter
    near = max(NEAR_FRACTION * diameter, float(z.min()) - pad)
    far = max(float(z.max()) + pad, near + pad)
    return near, far


def apply_camera(plotter: Any, camera: Camera, vertices: np.ndarray | None = None) -> None:
    """Point ``plotter``'s camera exactly as ``camera`` (``docs/camera.md``); the clipping range is set
    around ``vertices`` (N, 3) world (default: everything in the plotter's scene)."""
    vc = plotter.renderer.GetActiveCamera()
    vc.SetPosition(*map(float, camera.eye))
    vc.SetFocalPoint(*map(float, camera.target))
    vc.SetViewUp(*map(float, camera.up))
    vc.SetWindowCenter(0.0, 0.0)
    vc.SetUseHorizontalViewAngle(False)
    if hasattr(vc, "parallel_projection"):  # pyvista's camera caches the flag: set it through pyvista
        vc.parallel_projection = not camera.perspective
    vc.SetParallelProjection(not camera.perspective)
    if camera.fov_deg is not None:  # perspective
        vc.SetViewAngle(float(camera.fov_deg))
    elif camera.ortho_height is not None:
        vc.SetParallelScale(float(camera.ortho_height) / 2.0)
    if vertices is None:
        b = np.asarray(plotter.renderer.ComputeVisiblePropBounds(), dtype=np.float64).reshape(3, 2)
        vertices = np.array(np.meshgrid(*b, indexing="ij")).reshape(3, -1).T
    vc.SetClippingRange(*clipping_range(camera, vertices))
    plotter.camera_set = True


def to_polydata(mesh: Mesh) -> Any:
    """The mesh as a ``pyvista.PolyData`` of triangles (same vertex and face order)."""
    pv = pyvista_module()
    return pv.PolyData.from_regular_faces(
        np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces, dtype=np.int64)
    )


def _check_size(plotter: Any, camera: Camera, img: np.ndarray) -> None:
    if img.shape[:2] != (camera.height, camera.width):
        raise PreviewError(
            f"VTK rendered {img.shape[1]}x{img.shape[0]} pixels instead of {camera.width}x{camera.height}"
        )


def render_face_ids(mesh: Mesh, camera: Camera, plotter: Any = None, *, culling: str | None = None) -> np.ndarray:
    """(H, W) int64: the mesh face seen at each pixel centre in a VTK render (-1: background).

    Faces are drawn unlit in flat colours that code ``face + 1`` in 24 bits (one pass per 2^24
    faces), with both sides visible and the depth test deciding, as a rasteriser samples pixel
    centres. ``plotter``: a plotter from :func:`new_plotter` to reuse (its actors are removed).
    ``culling``: ``"front"`` or ``"back"`` leaves those faces out (for checks; default none).
    """
    own = plotter is None
    if own:
        plotter = new_plotter(camera.width, camera.height)
    try:
        poly = to_polydata(mesh)
        n = mesh.n_faces
        ids = np.full((camera.height, camera.width), -1, dtype=np.int64)
        plotter.set_background((0.0, 0.0, 0.0))
        for start in range(0, max(n, 1), _IDS_PER_PASS):
            code = np.arange(n, dtype=np.int64) - start + 1
            code[(code < 1) | (code > _IDS_PER_PASS)] = 0  # faces of other passes draw as background
            rgb = np.stack([code & 255, (code >> 8) & 255, (code >> 16) & 255], axis=1).astype(np.uint8)
            poly.cell_data["lineart_id"] = rgb
            plotter.clear_actors()
            plotter.add_mesh(
                poly,
                scalars="lineart_id",
                rgb=True,
                lighting=False,
                show_scalar_bar=False,
                interpolate_before_map=False,
                culling=culling or False,
            )
            apply_camera(plotter, camera, mesh.vertices)
            img = np.asarray(plotter.screenshot(return_img=True, transparent_background=False))
            _check_size(plotter, camera, img)
            rgb = img[..., :3].astype(np.int64)
            c = rgb[..., 0] | (rgb[..., 1] << 8) | (rgb[..., 2] << 16)
            hit = c > 0
            ids[hit] = c[hit] - 1 + start
        if ids.max(initial=-1) >= n:
            raise PreviewError(
                "the VTK render returned colours that are not face codes (anti-aliasing or colour management is on)"
            )
        return ids
    finally:
        if own:
            plotter.close()


def render_shaded(mesh: Mesh, camera: Camera, plotter: Any = None, grey: float = SURFACE_GREY) -> np.ndarray:
    """(H, W, 3) uint8: the mesh flat-shaded in grey with a headlight, on white, through ``camera``."""
    own = plotter is None
    if own:
        plotter = new_plotter(camera.width, camera.height)
    try:
        pv = pyvista_module()
        plotter.clear_actors()
        plotter.remove_all_lights()
        plotter.add_light(pv.Light(light_type="headlight"))
        plotter.set_background((1.0, 1.0, 1.0))
        plotter.add_mesh(
            to_polydata(mesh), color=(grey, grey, grey), smooth_shading=False, show_scalar_bar=False, culling=False
        )
        apply_camera(plotter, camera, mesh.vertices)
        img = np.asarray(plotter.screenshot(return_img=True, transparent_background=False))[..., :3]
        _check_size(plotter, camera, img)
        return np.ascontiguousarray(img)
    finally:
        if own:
            plotter.close()


def _hex_rgb(color: str) -> tuple[int, int, int]:
    return int(color[1:3], 16), int(color[3:5], 16), int(color[5:7], 16)


def tone_table(mesh: Mesh, options: ToneOptions) -> np.ndarray:
    """(M, N, 3) uint8: the fill colour of each (material, tone), as the drawing's ``tones``
    layer fills its regions (:meth:`lineart.fills.tones.Shading.fill`)."""
    from lineart.mesh.model import DEFAULT_COLOR

    ramp, shade = options.ramp, options.shading
    mats = mesh.materials or ()
    n_mat = max(len(mats), int(mesh.face_material.max(initial=0)) + 1)
    base = [mats[m].color if m < len(mats) else DEFAULT_COLOR for m in range(n_mat)]
    return np.array([[_hex_rgb(shade.fill(b, cel)) for cel in ramp.cel_colors] for b in base], dtype=np.uint8).reshape(
        n_mat, ramp.n_tones, 3
    )


def tone_polydata(mesh: Mesh, camera: Camera, options: ToneOptions) -> tuple[Any, dict[str, Any]]:
    """The mesh coloured by its cel tones for ``camera`` (``lineart.fills.tones``: the normal
    turned towards the viewer, ``i = clip(n . L, 0, 1)``, tone = thresholds at or below ``i``)
    and the ``add_mesh`` keywords that show it unlit.

    Flat tones: one colour per face, exactly the tone the drawing gives the face. Smooth tones:
    ``n . L`` from the vertex normals at each corner, interpolated across the face by the GPU
    and looked up per pixel in a table of :data:`SMOOTH_TONE_STEPS` steps per unit of ``i``, so
    tone boundaries are the drawing's iso-lines to within 1/``SMOOTH_TONE_STEPS`` of ``i``."""
    from lineart.lines.edges import front_facing

    pv = pyvista_module()
    light = options.light_direction(camera)
    side = np.where(front_facing(mesh, camera), 1.0, -1.0)
    table = tone_table(mesh, options)
    mat = np.asarray(mesh.face_material, dtype=np.int64)
    ramp = options.ramp
    if not options.smooth:
        poly = to_polydata(mesh)
        tone = ramp.tone((mesh.face_normals @ light) * side)
        poly.cell_data["lineart_tone"] = table[mat, tone]
        return poly, {"scalars": "lineart_tone", "rgb": True, "preference": "cell"}
    # smooth: unshared corners carry 2*material + i, so one lookup table serves every material
    n_faces = mesh.n_faces
    corner = np.clip((mesh.vertex_normals @ light)[mesh.faces] * side[:, None], 0.0, 1.0)
    poly = pv.PolyData.from_regular_faces(
        np.asarray(mesh.vertices, dtype=np.float64)[mesh.faces].reshape(-1, 3),
        np.arange(3 * n_faces, dtype=np.int64).reshape(n_faces, 3),
    )
    poly.point_data["lineart_tone"] = (2.0 * mat[:, None] + corner).reshape(-1)
    n_mat = len(table)
    x = (np.arange(2 * n_mat * SMOOTH_TONE_STEPS) + 0.5) / SMOOTH_TONE_STEPS  # step centres
    m = np.floor(x / 2.0).astype(np.int64)
    rgb = table[m, ramp.tone(np.minimum(x - 2.0 * m, 1.0))]
    lut = pv.LookupTable()
    lut.values = np.column_stack([rgb, np.full(len(rgb), 255, dtype=np.uint8)])
    lut.scalar_range = (0.0, 2.0 * n_mat)
    return poly, {
        "scalars": "lineart_tone",
        "cmap": lut,
        "clim": (0.0, 2.0 * n_mat),
        "interpolate_before_map": True,
        "preference": "point",
    }


def _segments_polydata(world: np.ndarray) -> Any:
    """(N, 2, 3) world segments -> a ``pyvista.PolyData`` of N two-point lines."""
    pv = pyvista_module()
    n = len(world)
    pts = np.ascontiguousarray(world.reshape(-1, 3), dtype=np.float64)
    cells = np.column_stack([np.full(n, 2), 2 * np.arange(n), 2 * np.arange(n) + 1]).ravel()
    return pv.PolyData(pts, lines=cells)


def add_drawing(plotter: Any, drawing: Drawing, *, line_width: float = 2.0, hidden_opacity: float = 0.45) -> None:
    """Add the drawing's pieces to ``plotter`` as 3D lines coloured per layer (see
    :data:`LAYER_COLORS`). Visible lines are depth-tested (the surface is pushed back with a
    polygon offset so lines on it win); hidden ones are drawn faint over everything.
    ``drawing.pieces`` must be set (drawings made by :class:`lineart.Renderer` have it)."""
    from lineart.lines.edges import LINE_LAYERS

    strokes = getattr(drawing, "pieces", None)
    if strokes is None:
        raise OptionError(
            "this drawing carries no 3D pieces (drawing.pieces is None): "
            "make it with lineart.render or lineart.Renderer"
        )
    visible = strokes.qi == 0
    for index, (name, _flag) in enumerate(LINE_LAYERS):
        sel = visible & (strokes.layer == index)
        if sel.any():
            plotter.add_mesh(
                _segments_polydata(strokes.world[sel]),
                color=LAYER_COLORS.get(name, (0, 0, 0)),
                line_width=line_width,
                lighting=False,
                name=f"lineart-{name}",
                render_lines_as_tubes=False,
            )
    hid = ~visible
    if hid.any() and "hidden" in drawing.layer_names:
        actor = plotter.add_mesh(
            _segments_polydata(strokes.world[hid]),
            color=LAYER_COLORS["hidden"],
            line_width=max(1.0, line_width / 2),
            opacity=hidden_opacity,
            lighting=False,
            name="lineart-hidden",
        )
        _draw_on_top(plotter, actor)


def _draw_on_top(plotter: Any, actor: Any) -> None:
    """Move ``actor`` to an overlay renderer (layer 1) that shares the camera, so it is drawn
    over the surface regardless of depth."""
    import vtk

    win = plotter.render_window
    overlay = vtk.vtkRenderer()
    overlay.SetLayer(1)
    overlay.InteractiveOff()
    overlay.SetActiveCamera(plotter.renderer.GetActiveCamera())
    win.SetNumberOfLayers(max(2, win.GetNumberOfLayers()))
    plotter.renderer.RemoveActor(actor)
    overlay.AddActor(actor)
    win.AddRenderer(overlay)
    plotter._lineart_overlay = overlay  # keep a reference for the plotter's lifetime


def preview(
    source: Any,
    camera: Camera | dict | str | None = None,
    *,
    drawing: Drawing | None = None,
    view: str = "iso",
    ortho: bool = False,
    size: tuple[int, int] | None = None,
    fov_deg: float | None = None,
    up_axis: str | None = None,
    crease_deg: float = DEFAULTS.crease_deg,
    hidden: bool = True,
    line_width: float = 2.0,
    off_screen: bool = False,
    notebook: bool | None = None,
    tones: ToneOptions | int | None = None,
) -> Any:
    """A ``pyvista.Plotter`` with the mesh flat-shaded and its classified edges as coloured 3D
    lines, through the same camera :func:`lineart.render` would use.

    ``source``: a path, trimesh object, :class:`~lineart.mesh.Mesh` or a
    :class:`lineart.Renderer` (reused). ``drawing``: show this drawing's pieces instead of
    rendering one (its camera is used). ``hidden``: show hidden pieces faint. Camera arguments as
    for :func:`lineart.render`. ``tones``: a number of tones (2 to 8) or
    :class:`~lineart.fills.options.ToneOptions`: the surface is drawn unlit in its cel tone
    colours (:func:`tone_polydata`) instead of flat-shaded grey. Call ``.show()`` on the result
    (a window, or inline in Jupyter) or ``.screenshot(path)`` with ``off_screen=True``.
    """
    from lineart.recipe import Renderer

    renderer = source if isinstance(source, Renderer) else Renderer(source, up_axis=up_axis)
    if drawing is None:
        drawing = renderer.render(
            camera,
            view=view,
            ortho=ortho,
            size=size,
            fov_deg=fov_deg,
            up_axis=up_axis,
            crease_deg=crease_deg,
            hidden=hidden,
        )
    cam = drawing.camera
    pv = pyvista_module()
    plotter = new_plotter(cam.width, cam.height, off_screen=off_screen, notebook=notebook)
    plotter.add_light(pv.Light(light_type="headlight"))
    from lineart.fills.options import ToneOptions

    tone_opts = tones if isinstance(tones, ToneOptions) or tones is None else ToneOptions.build(tones)
    if tone_opts is None:
        mesh_actor = plotter.add_mesh(
            to_polydata(renderer.mesh),
            color=(SURFACE_GREY,) * 3,
            smooth_shading=False,
            show_scalar_bar=False,
            name="lineart-mesh",
        )
    else:
        poly, kwargs = tone_polydata(renderer.mesh, cam, tone_opts)
        mesh_actor = plotter.add_mesh(poly, lighting=False, show_scalar_bar=False, name="lineart-mesh", **kwargs)
    mapper = mesh_actor.GetMapper()
    mapper.SetResolveCoincidentTopologyToPolygonOffset()
    mapper.SetRelativeCoincidentTopologyPolygonOffsetParameters(2.0, 2.0)
    add_drawing(plotter, drawing, line_width=line_width)
    apply_camera(plotter, cam, renderer.mesh.vertices)
    return plotter


def screenshot(source: Any, path: str | Path, camera: Camera | dict | str | None = None, **kwargs: Any) -> None:
    """Render :func:`preview` off-screen and write it as a PNG (atomically)."""
    from lineart.core.atomic import atomic_write_bytes
    from lineart.output.raster import png_bytes

    plotter = preview(source, camera, off_screen=True, **kwargs)
    try:
        img = np.asarray(plotter.screenshot(return_img=True, transparent_background=False))[..., :3]
    finally:
        plotter.close()
    atomic_write_bytes(Path(path), png_bytes(img))


__all__ = [
    "preview",
    "screenshot",
    "has_display",
    "apply_camera",
    "clipping_range",
    "new_plotter",
    "render_face_ids",
    "render_shaded",
    "add_drawing",
    "to_polydata",
    "tone_polydata",
    "tone_table",
    "pyvista_module",
    "PreviewError",
    "LAYER_COLORS",
]
