"""The Python API: a mesh in, a :class:`~lineart.drawing.Drawing` out.

``render(mesh_or_path, ...)`` runs the whole pipeline once. :class:`Renderer` keeps a cleaned
mesh and its Embree scene so that many cameras reuse them (the scene is the most expensive
single step on big meshes).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

import lineart.lines.chains as chains
import lineart.lines.hidden as hidden_lines
from lineart.core.camera import DEFAULT_FOV_DEG, DEFAULT_SIZE, Camera, named_view, up_axis_rotation
from lineart.core.paths import Paths
from lineart.core.threads import Background
from lineart.drawing import Drawing, Layer
from lineart.lines.cuts import near_cuts
from lineart.lines.edges import LINE_LAYERS, EdgeSet, classify
from lineart.lines.intersections import IntersectionSegments, PierceEvents, intersection_segments, pierce_events
from lineart.lines.visibility import Candidates, Occluder, Pieces, resolve
from lineart.mesh.clean import clean_mesh
from lineart.mesh.io import check_max_faces, read
from lineart.mesh.model import MAX_FACES, Mesh, Tolerances
from lineart.options import DEFAULTS, Options

if TYPE_CHECKING:
    from lineart.fills.options import ToneOptions
    from lineart.fills.tones import Regions

ProgressFn = Callable[[str], None]


def make_camera(
    mesh: Mesh, camera: Camera | dict | str | None = None, options: Options | None = None, **changes: Any
) -> Camera:
    """The camera of a drawing of ``mesh``: ``camera`` (a :class:`Camera`, a camera dict or a
    JSON file path, see ``docs/camera.md``) if given, else the options' camera: ``camera``
    (file), ``eye`` (with ``target``, ``up``, ``fov_deg`` or ``ortho_height``) or the named
    ``view`` auto-framed on the mesh, at ``size`` = (width, height) pixels. ``changes``: option
    fields over ``options``."""
    opts = Options.from_mapping(changes, base=options) if changes else (options or DEFAULTS)
    size = opts.size
    if camera is None and opts.camera is not None:
        camera = opts.camera
    if camera is not None:
        if isinstance(camera, Camera):
            cam = camera
        elif isinstance(camera, dict):
            cam = Camera.from_dict(camera)
        else:
            cam = Camera.from_file(camera)
        if size is not None:
            cam = Camera(cam.eye, cam.target, cam.up, cam.fov_deg, cam.ortho_height, size[0], size[1])
        return cam
    w, h = size if size is not None else DEFAULT_SIZE
    up_axis = opts.up_axis or mesh.up_axis
    if opts.eye is not None:
        target = opts.target if opts.target is not None else tuple((mesh.bounds[0] + mesh.bounds[1]) / 2)
        up = opts.up if opts.up is not None else tuple(up_axis_rotation(up_axis) @ np.array([0.0, 0.0, 1.0]))
        if opts.ortho_height is not None:
            return Camera(np.asarray(opts.eye), np.asarray(target), np.asarray(up), None, opts.ortho_height, w, h)
        fov = DEFAULT_FOV_DEG if opts.fov_deg is None else opts.fov_deg
        return Camera(np.asarray(opts.eye), np.asarray(target), np.asarray(up), fov, None, w, h)
    return named_view(
        opts.view,
        mesh.used_vertices,
        up_axis=up_axis,
        ortho=opts.ortho,
        width=w,
        height=h,
        fov_deg=DEFAULT_FOV_DEG if opts.fov_deg is None else opts.fov_deg,
        sphere=mesh.bounding_sphere,
    )


class Scene:
    """A cleaned mesh with its Embree scene and view-independent arrays, ready to draw from any
    camera (:meth:`draw`); :class:`lineart.Renderer` adds the whole recipe on top.

    ``source``: a path, ``trimesh.Trimesh``, ``trimesh.Scene`` or :class:`~lineart.mesh.Mesh`
    (used as is). ``up_axis`` overrides the format's world up; ``tolerances`` the cleaning.
    ``max_faces``: refuse inputs with more triangles (None: no limit), checked before the heavy
    work; ``drop_nan``: drop faces using NaN/inf vertices (a warning) instead of refusing.
    ``warnings``: what loading dropped, repeated in every drawing's ``warnings``. The Embree scene
    is built on first use; without a ``threads`` limit the first :meth:`draw` builds it in a
    thread while it classifies the edges (``timings['embree_scene']`` is then that thread's
    time, and the drawing's ``stats['seconds']['embree_overlap']`` the seconds it shared with
    ``classify``).
    """

    def __init__(
        self,
        source: Any,
        *,
        up_axis: str | None = None,
        tolerances: Tolerances = Tolerances(),
        progress: ProgressFn | None = None,
        max_faces: int | None = MAX_FACES,
        drop_nan: bool = False,
        threads: int | None = None,
    ) -> None:
        from lineart.core.threads import blas_threads, check_threads

        self.threads = check_threads(threads)
        with blas_threads(self.threads):
            self._init(
                source,
                up_axis=up_axis,
                tolerances=tolerances,
                progress=progress,
                max_faces=max_faces,
                drop_nan=drop_nan,
            )

    def _init(
        self,
        source: Any,
        *,
        up_axis: str | None,
        tolerances: Tolerances,
        progress: ProgressFn | None,
        max_faces: int | None,
        drop_nan: bool,
    ) -> None:
        self.timings: dict[str, float] = {}
        self._progress = progress
        self.warnings: list[str] = []
        t = time.perf_counter()
        if isinstance(source, Mesh):
            check_max_faces(source.name, source.n_faces, max_faces)
            self.mesh = source
            self.warnings = [f"{source.name}: {note}" for note in source.report.notes]
        else:
            import trimesh  # noqa: F401  (timed apart: a fixed cost per process, not per face)

            self.timings["import"] = time.perf_counter() - t
            t = time.perf_counter()
            self._say("loading mesh")
            raw = read(source, up_axis=up_axis, max_faces=max_faces, drop_nan=drop_nan)
            self.warnings = [f"{raw.name}: {note}" for note in raw.report.notes]
            self.timings["load"] = time.perf_counter() - t
            t = time.perf_counter()
            self._say("cleaning mesh")
            self.mesh = clean_mesh(raw, tolerances, threads=self.threads)
            self.timings["clean"] = time.perf_counter() - t
        self._occluder: Occluder | None = None
        self._building: Background | None = None
        self._intersections: tuple[PierceEvents, IntersectionSegments] | None = None

    def _say(self, msg: str) -> None:
        if self._progress is not None:
            self._progress(msg)

    @property
    def occluder(self) -> Occluder:
        """The Embree scene (built on first use, then reused; waits for a build
        :meth:`_start_occluder` began)."""
        if self._occluder is None:
            if self._building is not None:
                building, self._building = self._building, None
                self._occluder = building.result()  # re-raises what the build raised
                self.timings["embree_scene"] = building.seconds
                return self._occluder
            self._say("building ray-tracing scene")
            t = time.perf_counter()
            self._occluder = Occluder(self.mesh, threads=self.threads)
            self.timings["embree_scene"] = time.perf_counter() - t
        return self._occluder

    def _start_occluder(self) -> None:
        """Begin building the Embree scene in a thread when it is not built yet, so that work
        needing no rays (the first view's classification) runs meanwhile; :attr:`occluder`
        joins it. Only with the libraries' own thread counts (``threads=None``): under a
        ``threads`` limit the build runs where it is needed, so that no more threads work at
        once than the limit. The scene is the same either way: only when it is built changes."""
        if self._occluder is not None or self._building is not None or self.threads is not None:
            return
        mesh = self.mesh
        _ = mesh.bounds, mesh.scale  # cached here, not raced for by the two threads
        self._say("building ray-tracing scene")
        self._building = Background(lambda: Occluder(mesh), start=True)

    @property
    def intersections(self) -> tuple[PierceEvents, IntersectionSegments]:
        """Pierce points of every mesh edge and the intersection segments they bound (computed
        once per mesh, view-independent)."""
        if self._intersections is None:
            occluder = self.occluder
            self._say("finding self-intersections")
            t = time.perf_counter()
            events = pierce_events(self.mesh, occluder)
            self._intersections = (events, intersection_segments(self.mesh, events))
            self.timings["intersections"] = time.perf_counter() - t
        return self._intersections

    def camera(
        self, camera: Camera | dict | str | None = None, options: Options | None = None, **changes: Any
    ) -> Camera:
        """See :func:`make_camera`."""
        return make_camera(self.mesh, camera, options, **changes)

    def draw(
        self,
        camera: Camera | dict | str | None = None,
        options: Options | None = None,
        *,
        tone_options: ToneOptions | None = None,
        line_style: Any = None,
        **changes: Any,
    ) -> Drawing:
        """Draw the mesh from ``camera`` (default: the options' camera) in image pixels: the line
        layers (:mod:`lineart.lines`), the smooth-surface curves (:mod:`lineart.curves`) and
        the tones and hatching of ``tone_options`` (:mod:`lineart.fills`; resolved by the
        recipe, :func:`lineart.recipe.tone_options`). ``line_style``: the style the drawing
        writes itself with. ``options`` / ``changes``: :class:`lineart.options.Options` (lines,
        curves, light). Page, sheet and plot preparation are the recipe's
        (:func:`lineart.recipe.make`)."""
        from lineart.core.threads import blas_threads, stage_threads

        opts = Options.from_mapping(changes, base=options) if changes else (options or DEFAULTS)
        with blas_threads(self.threads), stage_threads(self.threads):
            return self._draw(camera, opts, tone_options, line_style)

    def _draw(
        self, camera: Camera | dict | str | None, opts: Options, tone_options: ToneOptions | None, line_style: Any
    ) -> Drawing:
        crease_deg, hidden, max_qi = opts.crease_deg, opts.hidden, opts.max_qi
        intersections, perceptual, lines = opts.intersections, opts.perceptual, opts.lines
        light, light_camera = opts.light, opts.light_camera
        from lineart.curves.options import CurveOptions
        from lineart.lines.perceptual import (
            add_bevels,
            bevel_edge_count,
            drop_redundant_bevels,
            drop_redundant_folds,
            perceptible,
        )

        suggestive: Any = opts.suggestive_threshold if opts.suggestive_threshold is not None else opts.suggestive
        terminator: Any = opts.terminator_levels if opts.terminator_levels is not None else opts.terminator
        curve_opts = CurveOptions.build(opts.contours, suggestive, terminator, opts.smooth_deg)
        tone_opts = tone_options
        cam = make_camera(self.mesh, camera, opts)
        self._start_occluder()  # built while the edges are classified (no rays needed there)
        building = self._building

        t = time.perf_counter()
        self._say("classifying edges")
        edges = classify(self.mesh, cam, crease_deg, cull=not hidden)
        t_classified = time.perf_counter()
        occluder = self.occluder  # the first ray is cast below
        t_joined = time.perf_counter()
        bevel_edges = 0
        if perceptual and lines:
            edges = add_bevels(self.mesh, cam, occluder, edges, crease_deg)
            bevel_edges = bevel_edge_count(self.mesh, crease_deg)
        edges = dataclasses.replace(edges, facing=None)  # per-face arrays: not kept past here
        timings: dict[str, float] = dict(self.timings)
        timings["embree_scene"] = self.timings.get("embree_scene", 0.0)
        timings["classify"] = t_classified - t
        timings["bevels"] = time.perf_counter() - t_joined  # linear in bevel_edges, not in the faces
        if building is not None:  # the seconds counted in both embree_scene and classify
            timings["embree_overlap"] = max(0.0, min(building.ended, t_classified) - max(building.started, t))

        events, segments = self.intersections
        timings["intersections"] = self.timings.get("intersections", 0.0)
        # without line layers (tones or hatching only) no line is decided at all
        drawn = edges if lines else edges.select(np.zeros(len(edges), dtype=bool))
        if not lines:
            curve_opts = None
        cuts = near_cuts(self.mesh, cam) if lines else None
        cands = Candidates.build(
            self.mesh, drawn, segments if (intersections and lines) else None, len(events), cuts=cuts
        )

        t = time.perf_counter()
        self._say(f"resolving visibility of {len(cands)} lines")
        depth = int(max_qi) if (hidden and max_qi) else 0
        strokes = resolve(self.mesh, cands, cam, occluder, events=events, max_qi=depth, timings=timings)
        timings["visibility"] = time.perf_counter() - t
        if perceptual:
            t = time.perf_counter()
            strokes = perceptible(self.mesh, cam, occluder, strokes, crease_deg)
            timings["perceptual"] = time.perf_counter() - t
        strokes = drop_redundant_folds(strokes)
        strokes = drop_redundant_bevels(self.mesh, strokes)
        if curve_opts is not None:
            self._say("smooth-surface curves")
            strokes, curve_layers, curve_stats = curve_opts.draw(
                self.mesh,
                cam,
                occluder,
                strokes,
                cands,
                crease_deg=crease_deg,
                tone_options=tone_opts,
                light=light,
                light_camera=light_camera,
                max_qi=depth,
                hidden=hidden,
                timings=timings,
            )

        outer = None
        if lines:  # silhouette pieces with background beyond them, for styles' outer widths
            from lineart.style.brush import outer_pieces

            t = time.perf_counter()
            outer = outer_pieces(cam, occluder, strokes)
            timings["outer"] = time.perf_counter() - t
        t = time.perf_counter()
        self._say("chaining")
        layers = build_layers(strokes, hidden=hidden, max_qi=max_qi, camera=cam, outer=outer)
        if curve_opts is not None:
            layers = finish_layers(layers, curve_layers, curve_opts.smooth)
        if hidden and not opts.hidden_under_visible:  # visible wins (lineart.lines.hidden)
            visible = [layer.paths for layer in layers if layer.kind == "lines" and layer.name != "hidden"]
            for layer in layers:
                if layer.kind == "lines" and layer.name == "hidden":
                    layer.paths = hidden_lines.visible_wins(layer.paths, visible, perspective=cam.perspective)
        timings["chain"] = time.perf_counter() - t
        regions: Regions | None = None
        if tone_opts is not None:
            t = time.perf_counter()
            self._say("tone regions")
            extra, regions = tone_layers(
                self.mesh,
                cam,
                occluder,
                tone_opts,
                segments=segments,
                events=events,
                line_layers=layers if lines else [],
                timings=timings,
            )
            layers = extra + layers  # the tones layer lies below the line layers
            timings["tones"] = time.perf_counter() - t
        if not lines:
            layers = [layer for layer in layers if layer.kind != "lines"]

        drawing = Drawing(
            camera=cam,
            layers=layers,
            settings={
                "mesh": self.mesh.name,
                "crease_deg": float(crease_deg),
                "hidden": bool(hidden),
                "max_qi": None if max_qi is None else int(max_qi),
                "intersections": bool(intersections),
                "perceptual": bool(perceptual),
                **({"hidden_under_visible": True} if hidden and opts.hidden_under_visible else {}),
            },
            stats={
                "faces": self.mesh.n_faces,
                "candidate_edges": len(edges),
                "bevel_edges": bevel_edges,
                "intersection_segments": len(segments),
                "edge_counts": _edge_counts(edges),
                "pieces": len(strokes),
                "paths": {layer.name: len(layer.paths) for layer in layers},
                "seconds": timings,
            },
        )
        drawing.pieces = strokes
        drawing.outer = outer
        if line_style is not None:
            drawing.style = line_style
            drawing.settings["style"] = line_style.name
        if curve_opts is not None:
            drawing.settings.update(curve_opts.settings(tone_opts, crease_deg))
            drawing.stats["curves"] = curve_stats
        if tone_opts is not None and regions is not None:  # regions are drawn exactly when tones are
            drawing.settings["tones"] = tone_opts.settings(cam)
            drawing.stats["regions"] = regions.stats
        if not lines:
            drawing.settings["lines"] = False
        if all(len(layer) == 0 for layer in layers):
            drawing.warnings.append("nothing of the mesh is visible from this camera (empty drawing)")
        drawing.warnings[:0] = self.warnings
        return drawing


def _edge_counts(edges: EdgeSet) -> dict[str, int]:
    from lineart.lines.edges import EdgeType

    return {name.lower(): edges.count(flag) for name, flag in EdgeType.__members__.items()}


def build_layers(
    strokes: Pieces,
    *,
    hidden: bool = False,
    max_qi: int | None = None,
    camera: Camera | None = None,
    outer: np.ndarray | None = None,
) -> list[Layer]:
    """Chain visible pieces per line layer (and hidden ones into ``hidden``); empty layers are
    kept here and left out by the SVG writer. With ``camera`` the paths carry the ``depth``
    of every vertex, with ``outer`` ((N,) bool per piece, :func:`lineart.style.brush.outer_pieces`)
    the ``outer`` flag of every segment (:data:`lineart.core.paths.ATTRS`)."""
    depth = None if camera is None else camera.depth(strokes.world.reshape(-1, 3)).reshape(-1, 2)

    def chain(sel: np.ndarray) -> Paths:
        ends = None if depth is None else {"depth": depth[sel]}
        pieces = None if outer is None else {"outer": np.asarray(outer, dtype=bool)[sel]}
        return chains.merge_collinear(
            chains.join(strokes.nodes[sel], strokes.px[sel], end_attrs=ends, piece_attrs=pieces)
        )

    layers: list[Layer] = []
    visible = strokes.qi == 0
    for index, (name, _flag) in enumerate(LINE_LAYERS):
        layers.append(Layer(name, chain(visible & (strokes.layer == index))))
    if hidden:
        sel = hidden_lines.hidden_mask(strokes.qi, strokes.types, max_qi)
        # one hidden layer; pieces of different types chain separately (types stay apart); -1:
        # non-manifold edges of no drawn type (hidden_lines.GEOMETRIC_TYPES), after the others
        parts = [chain(sel & (strokes.layer == index)) for index in (*range(len(LINE_LAYERS)), -1)]
        layers.append(Layer("hidden", Paths.concatenate(parts)))
    return layers


def finish_layers(layers: list[Layer], extra: dict[str, Paths], smooth: bool) -> list[Layer]:
    """The drawing's line layers with the curve layers in place: ``silhouette`` renamed
    ``contour`` (with ``smooth``; hairpin spikes shorter than
    :data:`lineart.curves.contours.SPIKE_PX` removed: two cusps a fraction of a pixel apart, a
    hand-over doubling back), ``terminator`` and ``suggestive`` after ``intersection`` (before
    ``hidden``); the curves' hidden pieces join the drawing's ``hidden`` layer."""
    out = []
    for layer in layers:
        if smooth and layer.name == "silhouette" and layer.kind == "lines":
            layer.name = "contour"
            from lineart.curves.contours import SPIKE_PX

            layer.paths = chains.drop_spikes(layer.paths, SPIKE_PX)
        out.append(layer)
    curves = [Layer(name, paths) for name, paths in extra.items() if name != "hidden"]
    if "hidden" in extra:  # hidden curve pieces join the drawing's hidden layer
        hid = next((layer for layer in out if layer.name == "hidden" and layer.kind == "lines"), None)
        if hid is None:
            out.append(Layer("hidden", extra["hidden"]))
        else:
            hid.paths = Paths.concatenate([hid.paths, extra["hidden"]])
    names = [layer.name for layer in out]
    at = names.index("intersection") + 1 if "intersection" in names else len(out)
    return out[:at] + curves + out[at:]


def tone_layers(
    mesh: Mesh,
    camera: Camera,
    occluder: Occluder,
    options: Any,
    *,
    segments: IntersectionSegments | None = None,
    events: PierceEvents | None = None,
    line_layers: list[Layer] | None = None,
    timings: dict[str, float] | None = None,
) -> tuple[list[Layer], Regions]:
    """The ``tones`` layer (kind ``regions``, if ``options.fill``) and the ``hatch-<tone>``
    layers (kind ``hatch``, if ``options.hatch``), in drawing order, and the regions
    (:class:`lineart.fills.tones.Regions`). ``line_layers`` give the drawing's bounds for
    page-mode hatching with ``fit="content"``."""
    from lineart.fills.hatch import hatch_tone_paths
    from lineart.fills.tones import regions as tone_regions

    regs = tone_regions(
        mesh,
        camera,
        occluder,
        options.light_direction(camera),
        options.ramp,
        smooth=options.smooth,
        segments=segments,
        events=events,
        shading=options.shading,
        timings=timings,
    )
    layers: list[Layer] = []
    if options.fill:
        layers.append(Layer("tones", Paths.empty(), kind="regions", regions=regs))
    if options.hatch is not None:
        t = time.perf_counter()
        bounds = [layer.paths for layer in line_layers or []]
        for name, paths in hatch_tone_paths(regs, options.hatch, camera, bounds):
            layers.append(Layer(name, paths, kind="hatch", regions=regs))
        if timings is not None:
            timings["tones_hatch"] = time.perf_counter() - t
    return layers, regs


__all__ = ["Scene", "make_camera", "build_layers", "finish_layers", "tone_layers"]
